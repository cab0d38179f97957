"""``robossl new-plugin NAME``: a plugin distribution that works on its first run."""

from __future__ import annotations

import argparse
import re
from importlib import resources
from pathlib import Path

from robossl.errors import ConfigError
from robossl.io import atomic_folder

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_]{0,39}$")


def tokens(name: str) -> dict[str, str]:
    """Placeholder -> value for a plugin called ``name``."""
    return {
        "__NAME__": name,
        "__PKG__": f"robossl_{name}",
        "__CLASS__": "".join(part.capitalize() for part in name.split("_")),
    }


def _fill(text: str, values: dict[str, str]) -> str:
    for token, value in values.items():
        text = text.replace(token, value)
    return text


def scaffold(name: str, directory: Path) -> Path:
    """Write the plugin ``robossl-<name>`` into ``directory/<name>`` and return that folder.

    Raises:
        ConfigError: the name is not a lowercase identifier, or the folder exists.
    """
    if not NAME_PATTERN.match(name):
        raise ConfigError(
            f"Plugin name {name!r} must be a lowercase identifier (letters, digits, '_', starting "
            f"with a letter, at most 40 characters), e.g. `robossl new-plugin grasping`."
        )
    target = directory / name
    if target.exists():
        raise ConfigError(f"{target} already exists; choose another name or `--dir`.")
    values = tokens(name)
    template = resources.files("robossl") / "templates" / "plugin"
    with atomic_folder(target) as staging, resources.as_file(template) as root:
        for source in sorted(Path(root).rglob("*.tmpl")):
            relative = source.relative_to(root).with_suffix("")
            parts = [values["__PKG__"] if p == "pkg" else _fill(p, values) for p in relative.parts]
            out = staging.joinpath(*parts)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(_fill(source.read_text(encoding="utf-8"), values), encoding="utf-8")
    return target


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="robossl new-plugin", description=__doc__)
    parser.add_argument("name", help="plugin name, e.g. grasping (distribution robossl-grasping)")
    parser.add_argument("--dir", type=Path, default=Path("plugins"), help="parent folder")
    args = parser.parse_args(argv)
    target = scaffold(args.name, args.dir)
    print(f"Created {target}. Next:")
    print(f"  pip install -e {target}")
    print(f"  robossl experiment={args.name}/quick")
    return 0
