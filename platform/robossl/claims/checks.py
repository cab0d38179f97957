"""``robossl plugins check`` for claims: every declared command composes as a run would.

A claim that points at an experiment nobody can launch is a claim nobody can re-measure, so
each tested claim's ``command`` is parsed as the CLI would parse it and composed with Hydra
(a sweep's first value standing for all of them); a claim that names a model or setting
under ``when`` must be measured by a command whose run has it.
"""

from __future__ import annotations

import shlex

from robossl.claims.declared import PluginClaims

__all__ = ["command_overrides", "command_problems"]


def command_overrides(command: str) -> list[str]:
    """The overrides of ``robossl [-m] OVERRIDE ...``, each sweep cut to its first value.

    Raises:
        ValueError: the command is not a ``robossl`` run.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    words = shlex.split(command)
    if not words or words[0] != "robossl":
        raise ValueError("it does not start with `robossl`")
    overrides = [w for w in words[1:] if w not in ("-m", "--multirun")]
    parsed = OverridesParser.create().parse_overrides(overrides)
    out = []
    for override, text in zip(parsed, overrides, strict=True):
        if override.is_sweep_override():
            first = next(iter(override.sweep_string_iterator()))
            prefix = text[: len(text) - len(text.partition("=")[2])]
            out.append(prefix + first)
        else:
            out.append(text)
    return out


def command_problems(plugins: tuple[PluginClaims, ...]) -> list[str]:
    """One sentence per claim whose command does not compose, or composes a run its own
    ``when`` would not count."""
    from robossl.testing import compose_config

    problems = []
    for plugin in plugins:
        for claim in plugin.claims:
            if claim.command is None:
                continue
            try:
                composed = compose_config(*command_overrides(claim.command))
            except Exception as exc:  # Hydra raises several types; each is the same fault here
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                problems.append(
                    f"claim {plugin.qualified(claim)}: its command `{claim.command}` does not "
                    f"compose ({first})"
                )
                continue
            if not claim.applies_to(composed):
                problems.append(
                    f"claim {plugin.qualified(claim)}: its command `{claim.command}` runs "
                    f"without {claim.describe_when()} (its `when`), so its run would not "
                    f"measure it"
                )
    return problems
