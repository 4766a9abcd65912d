"""Spaces (where a Q-table's shape comes from), Q-tables and their read-only arrays."""

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq.rl import Discrete, Product, SpaceError, zero_table


def test_product_numbers_row_major_by_hand():
    p = Product((8, 8))
    assert p.n == 64
    assert [p.encode(0, 0), p.encode(0, 7), p.encode(1, 0), p.encode(7, 7)] == [0, 7, 8, 63]
    assert p.decode(36) == (4, 4)
    # chapter 4's state index is this product: 8 (h - 1) + (g - 1)
    assert briq.state_index(5, 5) == 36 and briq.state_index(1, 8) == 7
    assert Product((7, 3)).encode(2, 1) == 7 and Product((2, 3, 4)).encode(1, 2, 3) == 23


@given(st.lists(st.integers(1, 9), min_size=1, max_size=4), st.data())
def test_product_encode_and_decode_are_inverse_bijections(sizes, data):
    p = Product(tuple(sizes))
    flat = data.draw(st.integers(0, p.n - 1))
    idx = p.decode(flat)
    assert p.encode(*idx) == flat
    assert all(0 <= i < n for i, n in zip(idx, sizes, strict=True))
    # neighbours in the last index are neighbours in the flat numbering
    if idx[-1] + 1 < sizes[-1]:
        assert p.encode(*idx[:-1], idx[-1] + 1) == flat + 1


@pytest.mark.parametrize(
    ("call", "message", "error"),
    [
        (lambda: Discrete(0), "Discrete.n must be a positive integer, got 0", SpaceError),
        (lambda: Product(()), "Product.sizes must not be empty", SpaceError),
        (
            lambda: Product((8, True)),
            "Product.sizes[1] must be a positive integer, got True",
            SpaceError,
        ),
        (
            lambda: Product((8, 8)).encode(8, 0),
            "index 0 must be an integer in [0, 8), got 8",
            SpaceError,
        ),
        (lambda: Product((8, 8)).encode(1), "expected 2 indices, got 1", SpaceError),
        (
            lambda: Product((8, 8)).decode(64),
            "index must be an integer in [0, 64), got 64",
            SpaceError,
        ),
        (
            lambda: zero_table(64, 0),
            "n_actions must be a positive integer, got 0",
            briq.QLearningError,
        ),
    ],
)
def test_bad_spaces_and_indices_are_named(call, message, error):
    with pytest.raises(error, match=re.escape(message)):
        call()


def test_discrete_contains():
    d = Discrete(8)
    assert d.contains(0) and d.contains(7)
    assert not (d.contains(8) or d.contains(-1) or d.contains(True) or d.contains(1.0))


def test_q_tables_are_read_only_and_updates_return_new_ones():
    q = zero_table(3, 2)
    assert q.shape == (3, 2) and not q.flags.writeable
    new = briq.q_update(q, 0, 1, 1.0, 2, alpha=0.5, gamma=0.9)
    assert not new.flags.writeable and new is not q
    assert new.tolist() == [[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]] and not q.any()
    with pytest.raises(ValueError, match="read-only"):
        new[0, 0] = 1.0


def test_the_learners_table_takes_its_shape_from_the_task():
    cfg = briq.LearnerConfig()
    learner = briq.init_learner(cfg)
    assert learner.q.shape == (cfg.task.n_states, cfg.task.n_actions) == (64, 8)
    assert not learner.q.flags.writeable
