"""Plugin arguments are checked against their annotations, in one place."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Literal

import pytest

from robossl.errors import ConfigError
from robossl.validation import Ge, PositiveFloat, PositiveInt, check_kwargs, describe, validated


class Plugin:
    def __init__(
        self,
        size: PositiveInt,
        lr: PositiveFloat = 1e-3,
        mode: Literal["fast", "exact"] = "fast",
        widths: tuple[int, ...] = (8,),
        names: Sequence[str] | str | None = None,
        dof: Annotated[int, Ge(2)] = 7,
    ):
        self.widths = widths


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"size": 0}, "`p.size=0` is invalid: Input should be greater than 0. Expected int (> 0)"),
        ({"size": 3, "lr": float("nan")}, "`p.lr=nan` is invalid"),
        ({"size": 3, "mode": "fats"}, "Expected 'fast' | 'exact'"),
        ({"size": True}, "a boolean is not a number"),
        ({"size": 3, "dof": 1}, "Expected int (>= 2)"),
        ({"size": 3, "lrr": 1.0}, "Did you mean `p.lr`?"),
        ({}, "`p` lacks the required argument(s) size"),
    ],
)
def test_bad_arguments_name_the_key_the_value_and_the_type(kwargs, expected):
    with pytest.raises(ConfigError) as err:
        check_kwargs(Plugin, kwargs, "p")
    assert expected in str(err.value)


def test_good_arguments_are_converted_as_annotated():
    checked = check_kwargs(Plugin, {"size": 3, "lr": 1, "widths": [4, 8], "names": ["a"]}, "p")
    assert checked == {"size": 3, "lr": 1.0, "widths": (4, 8), "names": ["a"]}


def test_validated_checks_calls_of_public_functions():
    @validated
    def solve(num_samples: PositiveInt, keep: PositiveInt = 1) -> int:
        return num_samples * keep

    assert solve(4, keep=2) == 8
    with pytest.raises(ConfigError, match="keep=0"):
        solve(4, keep=0)


def test_describe_reads_like_the_docs():
    assert describe(Sequence[Annotated[int, Ge(2)]]) == "Sequence[int (>= 2)]"
    assert describe(PositiveFloat) == "float (> 0, finite)"
    assert describe(str | None) == "str | None"


@dataclass(frozen=True)
class Study:
    """Settings several evaluators share, as one nested node."""

    num_pairs: PositiveInt = 4
    matcher: Literal["oracle", "sift"] = "oracle"


class UsesStudy:
    def __init__(self, steps: PositiveInt = 8, study: Study = Study()):  # noqa: B008 (frozen)
        self.study = study


def test_a_dataclass_argument_is_one_nested_node_checked_key_by_key():
    checked = check_kwargs(UsesStudy, {"study": {"num_pairs": 2}}, "evaluators.photobot.ransac")
    assert checked["study"] == Study(num_pairs=2, matcher="oracle")
    given = Study(matcher="sift")
    assert check_kwargs(UsesStudy, {"study": given}, "e")["study"] is given
    with pytest.raises(
        ConfigError, match=r"`evaluators.photobot.ransac.study.num_pairs=0` is invalid"
    ):
        check_kwargs(UsesStudy, {"study": {"num_pairs": 0}}, "evaluators.photobot.ransac")
    with pytest.raises(
        ConfigError, match=r"Did you mean `evaluators.photobot.ransac.study.matcher`"
    ):
        check_kwargs(UsesStudy, {"study": {"macher": "sift"}}, "evaluators.photobot.ransac")
    with pytest.raises(ConfigError, match=r"`e.study=3` is invalid"):
        check_kwargs(UsesStudy, {"study": 3}, "e")
