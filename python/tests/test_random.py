"""The counter-based draws: a pure function of (seed, robot, tick, stream)."""

import numpy as np

from swarmlab.random import Draws, bits, normal, uniform


def test_draws_depend_on_each_input_and_on_nothing_else():
    ids = np.arange(20)
    a = bits(1, ids, 5, (0, 1))
    assert (a == bits(1, ids, 5, (0, 1))).all()
    # A robot's draw does not depend on which other robots are in the block.
    assert (bits(1, ids[7:9], 5, (0, 1)) == a[:, 7:9]).all()
    for other in (bits(2, ids, 5, (0, 1)), bits(1, ids, 6, (0, 1)), bits(1, ids, 5, (2, 3))):
        assert (other != a).mean() > 0.99
    assert len(np.unique(a)) == a.size


def test_the_distributions_are_uniform_and_normal():
    u = uniform(3, np.arange(200_000), 9)[0]
    assert 0 < u.min() and u.max() < 1
    assert abs(u.mean() - 0.5) < 0.005
    z = normal(3, np.arange(200_000), 9)[0]
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01


def test_a_blocks_draws_are_the_same_draws():
    ids = np.arange(5, 15)
    d = Draws(9, ids, (0, 3))
    for tick in (0, 1, 77):
        assert (d.uniform(tick) == uniform(9, ids, tick, (0, 3))).all()
        assert (d.normal(tick) == normal(9, ids, tick, (0, 3))).all()
