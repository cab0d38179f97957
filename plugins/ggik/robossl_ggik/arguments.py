"""Argument types of the GGIK plugins beyond ``robossl.validation``'s, checked by the core.

The core validates every plugin's config keys against its constructor's annotations;
these say what a list argument must hold.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Literal

from pydantic import Field

from robossl.validation import PositiveFloat, PositiveInt

#: Robot sizes of Algorithm 2: at least two revolute joints.
DOF = Annotated[int, Field(ge=2)]
#: A non-empty list of DOFs (``random_dof``, ``dofs``).
DOFs = Annotated[Sequence[DOF], Field(min_length=1)]
#: A non-empty list of positive integers (``samples``).
PositiveInts = Annotated[Sequence[PositiveInt], Field(min_length=1)]
#: A non-empty list of positive floats (``eps``).
PositiveFloats = Annotated[Sequence[PositiveFloat], Field(min_length=1)]
#: Where an evaluator's test problems come from: the dataset's held-out split or new draws.
Source = Literal["val", "fresh"]
