"""The checks of configuration values, in one place: each names the key, the value and what is
valid, and raises ScenarioError before anything runs."""

import math
import typing

from drake_hid.errors import ScenarioError


def check_number(key: str, value, minimum=None, strict=False, maximum=None) -> None:
    """`value` is a finite number (not a bool), >= `minimum` (> with `strict`) and <= `maximum`
    where those are given."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{key} must be a finite number, got {value!r}")
    if minimum is not None and (value < minimum or (strict and value == minimum)):
        relation = ">" if strict else ">="
        raise ScenarioError(f"{key} must be {relation} {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ScenarioError(f"{key} must be <= {maximum}, got {value}")


def check_integer(key: str, value, minimum: int = 1) -> None:
    """`value` is an int (not a bool) >= `minimum`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        what = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise ScenarioError(f"{key} must be {what}, got {value!r}")


def check_one_of(key: str, value, valid) -> None:
    """`value` is one of `valid`."""
    if value not in valid:
        raise ScenarioError(f"{key} must be one of {list(valid)}, got {value!r}")


def check_member(key: str, value, union) -> None:
    """`value` is an instance of one of the tagged union `union`'s classes (a Python caller may
    pass anything where YAML gives only its tags)."""
    options = typing.get_args(union)
    if type(value) not in options:
        tags = ", ".join(f"!{option.__name__} {{...}}" for option in options)
        raise ScenarioError(f"{key} must be one of {tags} ({', '.join(o.__name__ for o in options)}"
                            f" in Python), got {value!r}")
