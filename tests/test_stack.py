"""The bookkeeping of a stack of agents, written once for every learner (``algos/stack.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_edu.algos.stack import Stack


class Parts:
    """An object of a stack: a shared setting, a value per agent, a row per agent, and a part with ``select``."""

    def __init__(self, stack: Stack) -> None:
        self.stack, self.setting = stack, "shared"
        self.rngs = [np.random.default_rng(s) for s in stack.seeds]
        self.theta = np.arange(len(stack) * 3, dtype=float).reshape(len(stack), 3)


def test_rows_and_values_per_agent_for_one_agent_and_for_a_stack():
    one, three = Stack(7), Stack([1, 2, 3])
    assert (one.stacked, one.agents, len(one), one.seeds) == (False, None, 1, [7])
    assert (three.stacked, three.agents, len(three)) == (True, 3, 3)
    x = np.zeros(4)
    assert one.rows(x).shape == (1, 4) and np.shares_memory(one.rows(x), x)  # a view: writes reach the agent
    assert three.rows(np.zeros((3, 4))).shape == (3, 4)
    assert one.per_agent([2.5]) == 2.5 and isinstance(one.per_agent([2.5]), float)
    np.testing.assert_array_equal(three.per_agent([1, 2, 3]), [1.0, 2.0, 3.0])
    assert one.pick(["a"]) == "a" and three.pick(["a", "b", "c"]) == ["a", "b", "c"]
    assert Stack.over([object(), object()]).agents == 2 and Stack.over(object()).agents is None
    with pytest.raises(ValueError, match="at least one seed"):
        Stack([])


def test_split_takes_each_attribute_the_one_way_its_kind_says():
    owner = Parts(Stack([10, 11, 12]))
    one = owner.stack.split(owner, 1, frozenset({"setting"}), frozenset({"rngs"}))
    assert one.stack.seeds == [11] and not one.stack.stacked
    assert one.rngs == [owner.rngs[1]]  # the same generator: the agent goes on as it would have
    np.testing.assert_array_equal(one.theta, [3.0, 4.0, 5.0])
    one.theta[:] = -1  # a copy: the stack keeps its own
    assert owner.theta.min() == 0 and one.setting == "shared"
    two = owner.stack.split(owner, [0, 2], frozenset({"setting"}), frozenset({"rngs"}))
    assert two.stack.seeds == [10, 12] and two.theta.shape == (2, 3)
    owner.unknown = {"kind": None}
    with pytest.raises(TypeError, match="does not know how to split 'unknown'"):
        owner.stack.split(owner, 1, frozenset({"setting"}), frozenset({"rngs"}))
    with pytest.raises(ValueError, match="single agent"):
        Stack(0).split(owner, 0, frozenset(), frozenset())


def test_a_single_agents_arrays_are_taken_and_put_back_with_their_shapes_checked():
    stack = Stack([5])  # a stack of one, as a training loop holds a single run
    theta = np.arange(6.0).reshape(1, 6)
    arrays = stack.arrays_of_one([("theta", theta)])
    assert arrays["theta"].shape == (6,) and np.shares_memory(arrays["theta"], theta)
    stack.load_one([("theta", theta)], {"theta": np.ones(6)})
    np.testing.assert_array_equal(theta, np.ones((1, 6)))
    with pytest.raises(ValueError, match=r"lacks 'theta' of shape \(6,\), not \(5,\): give another checkpoint"):
        stack.load_one([("theta", theta)], {"theta": np.ones(5)})
    with pytest.raises(ValueError, match="lacks 'theta'"):
        stack.load_one([("theta", theta)], {})
    with pytest.raises(ValueError, match="holds one agent"):
        Stack([1, 2]).arrays_of_one([("theta", np.zeros((2, 6)))])
