"""The target split of ``frugalrl transfer`` is made of whole episodes in every part (issue 19):
``--held-out 0.99`` used to leave one episode that was then cut into a 22/8 train/validation
split; a fraction that leaves a split without a whole episode is now refused, clearly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.data import Triplets, save_npz
from frugalrl.data.types import Transitions
from frugalrl.errors import EmptyDataError, ParameterError
from frugalrl.models.recommend import Split, split_by_episode
from frugalrl.transfer.entry import run_transfer


def _episode_of_row(lengths: list[int]) -> np.ndarray:
    return np.repeat(np.arange(len(lengths)), lengths)


def _assert_whole_episodes(split: Split, lengths: list[int]) -> None:
    ep = _episode_of_row(lengths)
    parts = [split.train, split.val, split.test]
    assert all(p.size > 0 for p in parts)
    assert np.array_equal(np.sort(np.concatenate(parts)), np.arange(sum(lengths)))
    owners = [set(ep[p].tolist()) for p in parts]
    assert not (owners[0] & owners[1] or owners[0] & owners[2] or owners[1] & owners[2])
    for part, eps in zip(parts, owners, strict=True):
        assert part.size == sum(lengths[e] for e in eps)  # every episode it touches, whole


def test_a_fraction_leaving_one_episode_for_training_and_validation_is_refused() -> None:
    lengths = [8, 12, 10, 10]
    with pytest.raises(ParameterError) as info:
        split_by_episode(40, lengths, 0.99, rng=np.random.default_rng(0))
    text = str(info.value)
    assert "holds out 3 of the 4 target episodes" in text and "lower --held-out" in text
    assert "\n" not in text


def test_two_episodes_cannot_be_split_into_three_whole_parts() -> None:
    with pytest.raises(EmptyDataError, match="2 episodes: a split into whole episodes needs"):
        split_by_episode(20, [10, 10], 0.2, rng=np.random.default_rng(0))


def test_one_trajectory_keeps_trailing_blocks_and_refuses_too_large_a_fraction() -> None:
    split = split_by_episode(40, None, 0.2, rng=np.random.default_rng(0))
    assert (len(split.train), len(split.val), len(split.test)) == (24, 8, 8)  # as before
    assert not split.by_episode
    with pytest.raises(ParameterError, match="leaves 1 of the 40 target rows"):
        split_by_episode(40, None, 0.99, rng=np.random.default_rng(0))


def test_the_default_split_of_episodes_is_unchanged() -> None:
    lengths = [30] * 5
    split = split_by_episode(150, lengths, 0.2, rng=np.random.default_rng(3))
    _assert_whole_episodes(split, lengths)
    assert (len(split.train), len(split.val), len(split.test)) == (90, 30, 30)


@settings(max_examples=200, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 40), min_size=3, max_size=12),
    frac=st.floats(0.01, 0.99),
    seed=st.integers(0, 2**16),
)
def test_every_split_is_whole_episodes_or_a_clear_refusal(
    lengths: list[int], frac: float, seed: int
) -> None:
    try:
        split = split_by_episode(sum(lengths), lengths, frac, rng=np.random.default_rng(seed))
    except ParameterError as exc:
        assert "lower --held-out" in str(exc)
        return
    assert split.by_episode
    _assert_whole_episodes(split, lengths)


def _episodic_target(path: Path, lengths: list[int], rng: np.random.Generator) -> Path:
    n = sum(lengths)
    s, a = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 1))
    ends = np.cumsum(lengths) - 1
    truncated = np.zeros(n, dtype=bool)
    truncated[ends] = True
    data = Transitions(s, a, np.zeros(n), 0.9 * s + 0.1 * a, np.zeros(n, dtype=bool), truncated)
    save_npz(path, data)
    return path


def test_transfer_refuses_the_fraction_before_writing(
    tmp_path: Path, rng: np.random.Generator, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.cli import main

    source = tmp_path / "src.npz"
    s, a = rng.uniform(-1, 1, (50, 3)), rng.uniform(-1, 1, (50, 1))
    save_npz(source, Triplets(s, a, 0.9 * s + 0.1 * a))
    target = _episodic_target(tmp_path / "tgt.npz", [8, 12, 10, 10], rng)
    out = tmp_path / "out"
    with pytest.raises(ParameterError, match="holds out 3 of the 4 target episodes"):
        run_transfer([source], target, out, held_out_fraction=0.99)
    assert not out.exists()
    argv = ["transfer", "--source", str(source), "--target", str(target), "--out", str(out)]
    assert main([*argv, "--held-out", "0.99", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("frugalrl: error: a held-out fraction of 0.99") and err.count("\n") == 1
    assert not out.exists()
