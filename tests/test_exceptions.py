import numpy as np
import pytest

from ropewind.exceptions import (
    InvalidInputError,
    JointLimitError,
    RopewindError,
    ScenarioError,
    UnreachableError,
)


def test_hierarchy_inherits_builtins():
    assert issubclass(InvalidInputError, ValueError)
    assert issubclass(UnreachableError, ValueError)
    assert issubclass(UnreachableError, RopewindError)
    assert issubclass(ScenarioError, InvalidInputError)


def test_structured_fields_and_message():
    e = UnreachableError("wrist beyond reach", position=[1.0, 2.0, 3.0], point_index=7)
    assert e.point_index == 7
    np.testing.assert_array_equal(e.position, [1.0, 2.0, 3.0])
    assert "pose 7" in str(e) and "wrist beyond reach" in str(e)
    j = JointLimitError(4, 2.5, -2.0, 2.0)
    assert j.joint == 4 and j.upper == 2.0 and "joint 4" in str(j)
    s = ScenarioError("must be positive", file="a.toml", key="rope.tension_N")
    assert "a.toml" in str(s) and "rope.tension_N" in str(s)
    with pytest.raises(ValueError):
        raise s
