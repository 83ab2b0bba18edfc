"""Tests of the target-model classes, their bundles and model choice
(frugalrl.models.target_models, frugalrl.models.save_predictor/load_predictor)."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Triplets
from frugalrl.errors import ConfigError, DataFormatError, EmptyDataError, ParameterError
from frugalrl.models import (
    PREDICTOR_KINDS,
    IdentityNormalizer,
    ModelEnv,
    ModelVecEnv,
    NetworkConfig,
    PredictorSpec,
    TargetModel,
    TrainSettings,
    TransitionModel,
    TransitionModelConfig,
    episode_split,
    fit_predictor,
    load_predictor,
    mountain_car_task,
    prediction_errors,
    save_predictor,
    select_predictor,
)
from frugalrl.models.bundles import _meta_digest
from frugalrl.models.testsets import uniform_box_triplets

from .._domains import LinearDomains

MC_TASK = mountain_car_task()

SMALL = TransitionModelConfig(
    train=TrainSettings(lr=0.003, batch_size=50, epochs=5),
    network=NetworkConfig(branch_hidden=(16,), trunk_hidden=(16,)),
)


def spec(kind: str, k: int = 1) -> PredictorSpec:
    return PredictorSpec(kind=kind, transition=SMALL, ensemble_size=k)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def mc_raw() -> Triplets:
    return uniform_box_triplets(300, rng=np.random.default_rng(0))


def linear_raw(n: int = 200, seed: int = 0) -> Triplets:
    """Linear dynamics in 'env units' (scaled and shifted so normalization matters)."""
    tr = LinearDomains().target(n, np.random.default_rng(seed))
    scale, shift = np.array([10.0, 0.1]), np.array([3.0, -1.0])
    return Triplets(tr.obs * scale + shift, tr.acts * 2.0, tr.next_obs * scale + shift)


@pytest.mark.parametrize("kind", PREDICTOR_KINDS)
def test_every_class_predicts_in_env_units(kind: str) -> None:
    raw = linear_raw()
    model = fit_predictor(spec(kind), raw, seed=0)
    pred = model.predict(raw.obs, raw.acts)
    assert pred.shape == raw.next_obs.shape and np.all(np.isfinite(pred))
    assert model.normalizer is not None and model.obs_dim == 2 and model.act_dim == 1
    if kind == "persistence":
        np.testing.assert_allclose(pred, raw.obs)
    if kind in ("linear", "linear_residual"):
        # Affine dynamics: least squares is exact, in normalized and in env units.
        np.testing.assert_allclose(pred, raw.next_obs, atol=1e-3 if kind != "linear" else 1e-6)


def test_linear_bootstrap_ensemble_has_no_disagreement_on_noiseless_linear_data() -> None:
    raw = linear_raw()
    ens = fit_predictor(spec("linear", 4), raw, seed=1)
    pred, spread = ens.predict_with_disagreement(raw.obs, raw.acts)
    np.testing.assert_allclose(pred, raw.next_obs, atol=1e-6)
    assert spread.shape == (len(raw),) and np.all(spread < 1e-6)
    assert ens.is_ensemble


def test_mlp_ensemble_disagrees_more_outside_the_data() -> None:
    raw = linear_raw()
    ens = fit_predictor(spec("mlp_delta", 3), raw, seed=2)
    _, inside = ens.predict_with_disagreement(raw.obs, raw.acts)
    far = raw.obs * 5.0
    _, outside = ens.predict_with_disagreement(far, raw.acts)
    assert np.all(inside > 0) and np.median(outside) > np.median(inside)
    single = fit_predictor(spec("mlp"), raw, seed=2)
    assert np.all(single.predict_with_disagreement(raw.obs, raw.acts)[1] == 0)


def test_same_seed_same_model_other_seed_differs() -> None:
    raw = linear_raw()
    a = fit_predictor(spec("mlp", 2), raw, seed=3).predict(raw.obs, raw.acts)
    b = fit_predictor(spec("mlp", 2), raw, seed=3).predict(raw.obs, raw.acts)
    c = fit_predictor(spec("mlp", 2), raw, seed=4).predict(raw.obs, raw.acts)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize(
    ("kind", "k"), [(k, 1) for k in PREDICTOR_KINDS] + [("mlp_delta", 2), ("linear_residual", 2)]
)
def test_bundle_round_trip(tmp_path: Path, kind: str, k: int) -> None:
    raw = linear_raw()
    model = fit_predictor(spec(kind, k), raw, seed=0, info={"note": "test"})
    save_predictor(tmp_path / "m", model)
    loaded = load_predictor(tmp_path / "m")
    assert isinstance(loaded, TargetModel) and loaded.spec == model.spec
    assert loaded.prediction_target == model.prediction_target
    np.testing.assert_array_equal(
        loaded.predict(raw.obs, raw.acts), model.predict(raw.obs, raw.acts)
    )
    assert TargetModel.load(model.save(tmp_path / "m2")).info["note"] == "test"


def test_model_env_from_bundle_equals_in_memory_model(tmp_path: Path, mc_raw: Triplets) -> None:
    model = fit_predictor(spec("mlp_delta"), mc_raw, seed=0)
    save_predictor(tmp_path / "b", model)
    envs = [ModelEnv(model, task=MC_TASK), ModelEnv.load(tmp_path / "b", task=MC_TASK)]
    obs = [e.reset(seed=5)[0] for e in envs]
    np.testing.assert_array_equal(obs[0], obs[1])
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        s0, s1 = envs[0].step(a), envs[1].step(a)
        np.testing.assert_array_equal(s0[0], s1[0])
        assert s0[1:4] == s1[1:4]
    # The bundle's normalizer is applied: same as the bare network with the right normalizers.
    assert model.normalizer is not None
    bare = ModelEnv(
        model.core,
        obs_normalizer=model.normalizer.obs,
        act_normalizer=model.normalizer.acts,
        task=MC_TASK,
    )
    o_b, _ = bare.reset(seed=5)
    o_m, _ = ModelEnv(model, task=MC_TASK).reset(seed=5)
    np.testing.assert_array_equal(o_b, o_m)


def test_vec_env_load_accepts_sb3_n_envs(tmp_path: Path, mc_raw: Triplets) -> None:
    model = fit_predictor(spec("linear"), mc_raw, seed=0)
    save_predictor(tmp_path / "b", model)
    venv = ModelVecEnv.load(tmp_path / "b", n_envs=3, seed=0, task=MC_TASK)
    assert venv.num_envs == 3 and venv.reset().shape == (3, 2)
    assert ModelVecEnv(model, n_envs=2, task=MC_TASK).num_envs == 2
    assert ModelVecEnv(model, task=MC_TASK).num_envs == 1
    with pytest.raises(ParameterError, match="differ"):
        ModelVecEnv(model, 2, n_envs=3, task=MC_TASK)
    with pytest.raises(ParameterError, match="positive integer"):
        ModelVecEnv(model, n_envs=0, task=MC_TASK)


def test_model_env_refuses_missing_or_doubled_normalizers(mc_raw: Triplets) -> None:
    model = fit_predictor(spec("linear"), mc_raw, seed=0)
    assert model.normalizer is not None
    with pytest.raises(ParameterError, match="carries its own normalizer"):
        ModelEnv(model, obs_normalizer=model.normalizer.obs, task=MC_TASK)
    with pytest.raises(ParameterError, match="no normalizer"):
        ModelEnv(TransitionModel(2, 1), task=MC_TASK)
    ident = IdentityNormalizer()
    ModelEnv(
        TransitionModel(2, 1), obs_normalizer=ident, act_normalizer=ident, task=MC_TASK
    )  # explicit: ok


def _rewrite_meta(d: Path, **changes: object) -> None:
    meta = json.loads((d / "meta.json").read_text())
    for k, v in changes.items():
        node = meta
        *path, last = k.split("__")
        for p in path:
            node = node[p]
        node[last] = v
    meta["meta_sha256"] = _meta_digest(meta)  # a consistent but edited file
    (d / "meta.json").write_text(json.dumps(meta))


def _rewrite_weights(d: Path, state: dict[str, torch.Tensor]) -> None:
    buf = io.BytesIO()
    torch.save(state, buf)
    (d / "weights.pt").write_bytes(buf.getvalue())
    _rewrite_meta(d, weights_sha256=hashlib.sha256(buf.getvalue()).hexdigest())


def test_bundle_refuses_bad_files(tmp_path: Path) -> None:
    raw = linear_raw()
    model = fit_predictor(spec("mlp"), raw, seed=0)
    good = tmp_path / "good"
    save_predictor(good, model)
    state = torch.load(good / "weights.pt", weights_only=True)

    def fresh(name: str) -> Path:
        d = tmp_path / name
        save_predictor(d, model)
        return d

    d = fresh("frac")
    _rewrite_meta(d, dims__obs_dim=2.7)
    with pytest.raises(DataFormatError, match=r"positive integer, got 2\.7"):
        load_predictor(d)
    d = fresh("frac_core")
    _rewrite_meta(d, core__dims__act_dim=1.0)
    with pytest.raises(DataFormatError, match="positive integer"):
        load_predictor(d)
    d = fresh("nan")
    bad = dict(state)
    key = next(k for k in bad if k.endswith("weight"))
    bad[key] = torch.full_like(bad[key], float("nan"))
    _rewrite_weights(d, bad)
    with pytest.raises(DataFormatError, match="NaN or infinite"):
        load_predictor(d)
    d = fresh("extra")
    _rewrite_weights(d, {**state, "core.extra": torch.zeros(1)})
    with pytest.raises(DataFormatError, match="do not fit the network"):
        load_predictor(d)
    lin = tmp_path / "lin"
    save_predictor(lin, fit_predictor(spec("linear"), raw, seed=0))
    lin_state = torch.load(lin / "weights.pt", weights_only=True)
    _rewrite_weights(lin, {**lin_state, "core.extra": torch.zeros(1)})
    with pytest.raises(DataFormatError, match="does not use"):
        load_predictor(lin)
    d = fresh("sha")
    (d / "weights.pt").write_bytes((d / "weights.pt").read_bytes()[:-10])
    with pytest.raises(DataFormatError, match="corrupt or truncated"):
        load_predictor(d)
    d = fresh("norm")
    _rewrite_meta(d, normalizer={"kind": "bogus"})
    with pytest.raises(DataFormatError):
        load_predictor(d)
    with pytest.raises(DataFormatError, match=r"no meta\.json"):
        load_predictor(tmp_path / "nothing")
    with pytest.raises(DataFormatError, match="obs_dim=3"):
        load_predictor(good, obs_dim=3)
    with pytest.raises(ParameterError, match="TargetModel"):
        save_predictor(tmp_path / "x", model.core)


def test_legacy_transition_model_loader_refuses_fractional_dims_and_nan(tmp_path: Path) -> None:
    from frugalrl.transfer import (
        load_transition_model,
        save_transition_model,
    )

    d = tmp_path / "t"
    save_transition_model(d, TransitionModel(2, 1))
    _rewrite_meta(d, dims__obs_dim=2.7)
    with pytest.raises(DataFormatError, match=r"2\.7"):
        load_transition_model(d)
    d2 = tmp_path / "t2"
    save_transition_model(d2, TransitionModel(2, 1))
    state = torch.load(d2 / "weights.pt", weights_only=True)
    key = next(iter(state))
    _rewrite_weights(d2, {**state, key: state[key] * float("inf")})
    with pytest.raises(DataFormatError, match="NaN or infinite"):
        load_transition_model(d2)


def test_episode_split_keeps_trajectories_whole() -> None:
    rng = np.random.default_rng(0)
    lengths = [30, 50, 20, 40, 60]
    train, val = episode_split(lengths, 0.25, rng=rng)
    assert len(train) + len(val) == 200 and not set(train) & set(val)
    ep = np.repeat(np.arange(5), lengths)
    for e in set(ep[val]):
        assert set(np.flatnonzero(ep == e)) <= set(val)  # whole episode held out
    assert len(val) >= 50 and len(set(ep[train])) >= 1
    tr1, va1 = episode_split([200], 0.2, rng=rng)
    np.testing.assert_array_equal(va1, np.arange(160, 200))  # trailing block
    np.testing.assert_array_equal(tr1, np.arange(160))
    with pytest.raises(ParameterError, match="val_fraction"):
        episode_split([10], 1.0, rng=rng)
    with pytest.raises(EmptyDataError):
        episode_split([], 0.2, rng=rng)
    with pytest.raises(EmptyDataError):
        episode_split([1], 0.2, rng=rng)


def test_select_predictor_chooses_on_validation_data() -> None:
    raw = linear_raw(300)
    norm = TripletNormalizer.from_data(raw, kind="zscore")
    data = norm.transform(raw)
    tr, va = episode_split([len(data)], 0.25, rng=np.random.default_rng(0))
    sel = select_predictor(
        [spec("persistence"), spec("linear"), spec("mlp")],
        data[tr],
        data[va],
        seed=0,
        normalizer=norm,
    )
    assert sel.choice == "linear" and set(sel.table) == {"persistence", "linear", "mlp"}
    assert sel.table["linear"]["median"] < sel.table["persistence"]["median"]
    assert sel.model.normalizer is norm
    err = prediction_errors(sel.model.normalized(), data[va])
    assert float(np.median(err)) == pytest.approx(sel.table["linear"]["median"])
    with pytest.raises(ParameterError, match="no candidate"):
        select_predictor([], data[tr], data[va], seed=0, normalizer=norm)
    with pytest.raises(EmptyDataError):
        select_predictor([spec("linear")], data[tr], data[:0], seed=0, normalizer=norm)


def test_bad_specs_and_inputs() -> None:
    with pytest.raises(ConfigError, match="kind"):
        PredictorSpec(kind="gp")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="ridge"):
        PredictorSpec(ridge=-1.0)
    with pytest.raises(ConfigError, match="ensemble_size"):
        PredictorSpec(ensemble_size=0)
    with pytest.raises(ConfigError, match="persistence"):
        PredictorSpec(kind="persistence", ensemble_size=3)
    with pytest.raises(ConfigError, match="unknown"):
        PredictorSpec.from_dict({"kind": "linear", "bogus": 1})
    raw = linear_raw(20)
    with pytest.raises(ParameterError, match="seed"):
        fit_predictor(spec("linear"), raw, seed=-1)
    with pytest.raises(ParameterError, match="TripletNormalizer"):
        fit_predictor(spec("linear"), raw, seed=0, normalizer=None, train_is_normalized=True)
    with pytest.raises(EmptyDataError):
        fit_predictor(spec("linear"), raw[:0], seed=0)
    model = fit_predictor(spec("linear"), raw, seed=0, normalizer=None)
    assert model.normalizer is None
    with pytest.raises(Exception, match="state columns"):
        model.predict(np.zeros((2, 3)), np.zeros((2, 1)))


def test_uncertainty_guard_penalizes_and_truncates(mc_raw: Triplets) -> None:
    from frugalrl.models import UncertaintyGuard

    ens = fit_predictor(spec("mlp_delta", 3), mc_raw, seed=0)
    plain, guarded = (
        ModelEnv(ens, task=MC_TASK),
        ModelEnv(ens, guard=UncertaintyGuard(penalty=10.0), task=MC_TASK),
    )
    plain.reset(seed=1)
    guarded.reset(seed=1)
    a = np.array([0.5], dtype=np.float32)
    s_p, s_g = plain.step(a), guarded.step(a)
    np.testing.assert_array_equal(s_p[0], s_g[0])  # same dynamics
    _, spread = ens.predict_with_disagreement(np.asarray([plain.reset(seed=1)[0]]), [[0.5]])
    assert spread[0] > 0
    assert s_g[1] == pytest.approx(s_p[1] - 10.0 * spread[0], rel=1e-5)
    tiny = ModelEnv(ens, guard=UncertaintyGuard(max_disagreement=1e-12), task=MC_TASK)
    tiny.reset(seed=1)
    _, _, terminated, truncated, info = tiny.step(a)
    assert truncated and not terminated and info == {"uncertain": True}
    venv = ModelVecEnv(
        ens, n_envs=2, seed=0, guard=UncertaintyGuard(max_disagreement=1e-12), task=MC_TASK
    )
    venv.reset()
    venv.step_async(np.zeros((2, 1), dtype=np.float32))
    _, _, dones, infos = venv.step_wait()
    assert dones.all() and all(i["uncertain"] and i["TimeLimit.truncated"] for i in infos)
    single = fit_predictor(spec("linear"), mc_raw, seed=0)
    ModelEnv(
        single, guard=UncertaintyGuard(), task=MC_TASK
    )  # a single model has zero disagreement: allowed
    with pytest.raises(ParameterError, match="predict_with_disagreement"):
        ident = IdentityNormalizer()
        ModelEnv(
            TransitionModel(2, 1),
            obs_normalizer=ident,
            act_normalizer=ident,
            guard=UncertaintyGuard(penalty=1.0),
            task=MC_TASK,
        )
    with pytest.raises(ParameterError, match="penalty"):
        UncertaintyGuard(penalty=-1.0)
    with pytest.raises(ParameterError, match="max_disagreement"):
        UncertaintyGuard(max_disagreement=0.0)


def test_calibrated_guard_uses_the_quantile_of_the_calibration_rows(mc_raw: Triplets) -> None:
    from frugalrl.errors import NonFiniteError
    from frugalrl.models import UncertaintyGuard

    ens = fit_predictor(spec("mlp_delta", 3), mc_raw, seed=0)
    _, u = ens.predict_with_disagreement(mc_raw.obs, mc_raw.acts)
    g = UncertaintyGuard.calibrated(ens, mc_raw.obs, mc_raw.acts, quantile=0.9, penalty=2.0)
    assert g.penalty == 2.0
    assert g.max_disagreement == pytest.approx(float(np.quantile(u, 0.9)))
    assert np.mean(u > g.max_disagreement) == pytest.approx(0.1, abs=0.01)
    top = UncertaintyGuard.calibrated(ens, mc_raw.obs, mc_raw.acts, quantile=1.0)
    assert top.max_disagreement == pytest.approx(float(u.max()))
    single = fit_predictor(spec("linear"), mc_raw, seed=0)
    with pytest.raises(ParameterError, match="disagreement"):
        UncertaintyGuard.calibrated(single, mc_raw.obs, mc_raw.acts, quantile=0.9)
    for q in (0.0, 1.5, float("nan"), True):
        with pytest.raises(ParameterError, match="quantile"):
            UncertaintyGuard.calibrated(ens, mc_raw.obs, mc_raw.acts, quantile=q)
    with pytest.raises(ParameterError, match="predict_with_disagreement"):
        UncertaintyGuard.calibrated(object(), mc_raw.obs, mc_raw.acts, quantile=0.9)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="at least one row"):
        UncertaintyGuard.calibrated(ens, mc_raw.obs[:0], mc_raw.acts[:0], quantile=0.9)
    bad = mc_raw.obs.copy()
    bad[0, 0] = np.nan
    with pytest.raises(NonFiniteError):
        UncertaintyGuard.calibrated(ens, bad, mc_raw.acts, quantile=0.9)


def test_discrete_action_encoding_travels_with_the_bundle(tmp_path: Path) -> None:
    from frugalrl.models import ActionEncoding

    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, (200, 2))
    idx = rng.integers(0, 2, (200, 1)).astype(float)
    nxt = s + 0.1 * (2 * idx - 1)  # action index 0 pushes down, 1 pushes up
    raw = Triplets(s, idx, nxt)
    enc = ActionEncoding("signed", 2)
    model = fit_predictor(spec("linear"), raw, seed=0, action_encoding=enc)
    np.testing.assert_allclose(model.predict(s, idx), nxt, atol=1e-6)
    save_predictor(tmp_path / "d", model)
    loaded = load_predictor(tmp_path / "d")
    assert loaded.action_encoding == enc
    np.testing.assert_allclose(loaded.predict(s, idx), nxt, atol=1e-6)
    with pytest.raises(ParameterError, match="integers"):
        loaded.predict(s[:1], np.array([[0.5]]))
    with pytest.raises(ConfigError, match="n_actions"):
        ActionEncoding("onehot")


def test_episode_split_does_not_hold_out_a_huge_episode_when_small_ones_fit() -> None:
    for seed in range(10):
        _, val = episode_split([500, 40, 30, 30], 0.15, rng=np.random.default_rng(seed))
        assert 90 <= len(val) <= 100  # 15 % of 600 from the small episodes, never the 500
    _, val = episode_split([500, 100], 0.2, rng=np.random.default_rng(0))
    assert len(val) == 100  # the only episode that fits
