"""Campaigns: seeded draws, contact points on the collision geometry, calibration, evaluation, Dask, resume."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from elasticjoint.campaigns import (
    CampaignConfig,
    calibrate_thresholds,
    load_threshold_calibration,
    parse_detector,
    roc,
    run_campaign,
    summarize,
)
from elasticjoint.campaigns.detectors import component_matrix, component_names
from elasticjoint.campaigns.generator import draw_run
from elasticjoint.campaigns.runner import chunks, simulate_chunk
from elasticjoint.campaigns.surfaces import LinkSurfaces
from elasticjoint.campaigns.threshold_calibration import cluster_size
from elasticjoint.cli import main
from elasticjoint.detection.events import quiet_mask
from elasticjoint.detection.thresholds import fit_threshold, window_maxima
from elasticjoint.errors import CalibrationError, ParameterError
from elasticjoint.model.loading import load_robot

SMALL = {"runs": 20, "duration": 5.0, "chunk": 10, "target_false_alarms_per_hour": 50.0}


def test_same_seed_same_campaign_other_seed_other_draws():
    a = CampaignConfig(seed=3, **SMALL)
    b = CampaignConfig(seed=3, **{**SMALL, "chunk": 1})
    c = CampaignConfig(seed=4, **SMALL)
    for i in range(4):
        assert draw_run(a, i).contacts == draw_run(b, i).contacts
        assert draw_run(a, i).noise_seed == draw_run(b, i).noise_seed
    p, q = CampaignConfig(robot="panda", seed=3, **SMALL), CampaignConfig(robot="panda", seed=3, **SMALL)
    np.testing.assert_array_equal(draw_run(p, 2).trajectory.q, draw_run(q, 2).trajectory.q)
    assert not np.array_equal(draw_run(p, 2).trajectory.q, draw_run(p, 3).trajectory.q)
    assert [draw_run(a, i).contacts for i in range(4)] != [draw_run(c, i).contacts for i in range(4)]
    seeds = {draw_run(a, i).noise_seed for i in range(4)}
    assert len(seeds) == 4


def test_contacts_lie_in_the_run_and_their_force_pushes_into_the_surface():
    cfg = CampaignConfig(robot="panda", seed=5, runs=30, duration=4.0, contacts_per_run=2)
    robot = load_robot("panda")
    data = robot.model.createData()
    profiles = set()
    for i in range(cfg.runs):
        d = draw_run(cfg, i)
        assert len(d.contacts) == 2
        for c in d.contacts:
            profiles.add(c.profile)
            assert cfg.start_margin <= c.start < c.end <= cfg.duration - cfg.settle + 1e-9
            length = c.end - c.start
            span = cfg.pulse_duration if c.profile == "pulse" else cfg.hold_duration
            assert span[0] - 1.5e-3 <= length <= span[1] + 1.5e-3
            assert cfg.magnitude[0] <= c.magnitude <= cfg.magnitude[1]
            assert np.linalg.norm(c.force) == pytest.approx(c.magnitude)
            q = d.trajectory.q[int(round(c.start / 1e-3))]
            pin.framesForwardKinematics(robot.model, data, q)
            normal_world = data.oMf[robot.frame_id(c.link)].rotation @ np.asarray(c.normal)
            assert np.dot(c.force, normal_world) <= 1e-9  # into the surface
        assert d.contacts[0].end + cfg.settle <= d.contacts[1].start + 1e-9  # disjoint slots
        lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
        assert np.all(d.trajectory.q >= lo - 1e-9) and np.all(d.trajectory.q <= hi + 1e-9)
    assert profiles == {"step", "ramp", "pulse"}


def test_surface_points_of_the_3r_cylinders():
    """Link 2 of the 3R is a cylinder of radius 0.1 m along x from 0 to 0.5 m: every point is on it."""
    robot = load_robot("elbow3r")
    s = LinkSurfaces(robot)
    assert set(s.links) == {"link1", "link2", "link3"}
    assert s.joints == {"link1": 1, "link2": 2, "link3": 3}
    assert s.area("link2") == pytest.approx(2 * np.pi * 0.1 * 0.5 + 2 * np.pi * 0.1**2)
    rng = np.random.default_rng(0)
    for _ in range(300):
        p = s.draw(rng, "link2")
        x, y, z = p.offset
        rho = np.hypot(y, z)
        side = abs(rho - 0.1) < 1e-9 and -1e-9 <= x <= 0.5 + 1e-9
        cap = (abs(x) < 1e-9 or abs(x - 0.5) < 1e-9) and rho <= 0.1 + 1e-9
        assert side or cap
        assert np.linalg.norm(p.normal) == pytest.approx(1.0)


def test_window_maxima_drops_windows_touching_a_contact():
    t = np.arange(0, 2001) * 1e-3  # 2 s: 8 windows of 0.25 s
    v = np.sin(7 * t)
    peaks = window_maxima(t, v, 0.25)
    assert peaks.shape == (8,)
    assert peaks[0] == pytest.approx(np.abs(v[:250]).max())
    quiet = ~((t > 0.6) & (t <= 0.8))  # touches window 2 (0.5-0.75) and 3 (0.75-1.0)
    assert window_maxima(t, v, 0.25, quiet).shape == (6,)


def test_calibration_hits_the_rate_on_gumbel_peaks():
    """Window peaks drawn from a known Gumbel, 400 runs of 40: the threshold is its quantile for the rate."""
    from scipy import stats

    rng = np.random.default_rng(1)
    n, R, k, w = 2, 400, 40, 0.25
    peaks = np.column_stack([stats.gumbel_r.rvs(loc=1.0 + c, scale=0.2, size=R * k, random_state=rng)
                             for c in range(1 + 3 * n)])
    cal = calibrate_thresholds(peaks, ["sigma", "r", "any(sigma,r)"], counts=[k] * R, n=n, rate_per_hour=1.0, window=w,
                    robot="x", case="y")
    assert (cal.runs, cal.block, cal.windows) == (R, k * w, R * k)
    p = 1.0 * w / 3600
    # a run's peak of k Gumbel windows is Gumbel too: its 1/h level is the windows' own
    assert cal.detectors["sigma"].thresholds[0] == pytest.approx(stats.gumbel_r.isf(p, 1.0, 0.2), rel=0.03)
    assert 1.0 <= cal.detectors["sigma"].cluster_size < 1.2  # independent windows: alarms come one at a time
    # r: two components -> each above its own 1/h level about half as often; the union gives 1/h
    eps_r = np.asarray(cal.detectors["r"].thresholds)
    union = 1 - np.prod([stats.gumbel_r.cdf(e, 2.0 + c, 0.2) for c, e in enumerate(eps_r)])
    assert union * 3600 / w == pytest.approx(1.0, rel=0.35)
    assert np.all(eps_r > [stats.gumbel_r.isf(p, 2.0 + c, 0.2) for c in range(2)])
    assert len(cal.detectors["any(sigma,r)"].thresholds) == 3
    lo, hi = cal.detectors["sigma"].ci_low[0], cal.detectors["sigma"].ci_high[0]
    assert lo < cal.detectors["sigma"].thresholds[0] < hi


def _mixture_rate(level: float, spread: float, w: float) -> float:
    """Windows per hour above ``level`` when each run's window peaks are Gumbel(s, 0.2 s), log s ~ N(0, spread)."""
    from scipy import stats

    x, weight = np.polynomial.hermite_e.hermegauss(80)
    s = np.exp(spread * x)
    return float(np.sum(weight / weight.sum() * stats.gumbel_r.sf(level, s, 0.2 * s))) * 3600 / w


def test_runs_of_different_motions_are_calibrated_as_runs_not_as_pooled_windows():
    """The residuals' noise scales with each motion's torque: every run has its own scale. The pooled
    windows' Gumbel puts the 1/h threshold where the true rate is several per hour; the runs' peaks,
    with the windows an alarming run holds, give at most the target (and not far below it)."""
    from scipy import stats

    rng = np.random.default_rng(0)
    R, k, w, spread = 240, 40, 0.25, 0.3
    s = np.repeat(np.exp(spread * rng.standard_normal(R)), k)
    peaks = stats.gumbel_r.rvs(loc=s, scale=0.2 * s, random_state=rng)
    cal = calibrate_thresholds(np.column_stack([peaks] * 4), ["sigma"], counts=[k] * R, n=1, rate_per_hour=1.0, window=w,
                    robot="x", case="y")
    d = cal.detectors["sigma"]
    assert 0.3 < _mixture_rate(d.thresholds[0], spread, w) <= 1.0
    assert d.cluster_size > 1.2  # a loud motion alarms in several windows
    pooled = fit_threshold(peaks, w, 1.0).threshold
    assert _mixture_rate(pooled, spread, w) > 2.5


def test_a_tail_its_own_runs_refute_is_replaced_by_a_heavier_one():
    """5 % of the runs from much noisier motions: one Gumbel of the run peaks fits the quiet ones and puts
    its threshold where the calibration runs exceed it far more often than the rate allows."""
    from scipy import stats

    from elasticjoint.campaigns.threshold_calibration import consistent_with_rate

    rng = np.random.default_rng(3)
    n, R, k, w = 1, 300, 40, 0.25
    scale = np.repeat(np.where(rng.random(R) < 0.05, 1.0, 0.2), k)
    mixture = stats.gumbel_r.rvs(loc=1.0, scale=scale, random_state=rng)
    run_peaks = mixture.reshape(R, k).max(axis=1)
    plain = fit_threshold(run_peaks, k * w, 1.0)  # the bare Gumbel fit of the runs' peaks
    expected = R * 1.0 * k * w / 3600
    assert not consistent_with_rate(run_peaks, plain.threshold, expected)
    cal = calibrate_thresholds(np.column_stack([mixture] * (1 + 3 * n)), ["sigma"], counts=[k] * R, n=n, rate_per_hour=1.0,
                    window=w, robot="x", case="y")
    d = cal.detectors["sigma"]
    eps = d.thresholds[0]
    assert eps > plain.threshold and d.method in ("gev", "empirical")
    assert consistent_with_rate(run_peaks, eps, expected / d.cluster_size)
    if d.method == "empirical":  # exceeded by max(1, round(E)) runs, its rate the windows above it
        j = max(1, round(expected / d.cluster_size))
        assert eps == np.sort(run_peaks)[::-1][j]
        assert d.false_alarms_per_hour == pytest.approx(d.observed_false_alarms * 3600 / (R * k * w))
    # runs of one Gumbel keep their Gumbel fit
    clean = stats.gumbel_r.rvs(loc=1.0, scale=0.2, size=R * k, random_state=rng)
    kept = calibrate_thresholds(np.column_stack([clean] * 4), ["sigma"], counts=[k] * R, n=n, rate_per_hour=1.0, window=w,
                     robot="x", case="y")
    c = kept.detectors["sigma"].cluster_size
    assert kept.detectors["sigma"].thresholds[0] == pytest.approx(
        fit_threshold(clean.reshape(R, k).max(axis=1), k * w, 1.0 / c).threshold, rel=1e-12)


def test_the_empirical_level_when_both_tails_are_refuted():
    """Run peaks no Gumbel or GEV fits (a few runs far above a tight bulk): the level is the run peak
    exceeded by max(1, round(E)) runs, its interval from the runs' bootstrap, its rate the windows above."""
    from elasticjoint.campaigns.threshold_calibration import checked_tail

    Z = np.r_[np.linspace(1.0, 1.01, 290), [5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0]]
    fit = fit_threshold(Z, 10.0, 1.0)
    checked, method = checked_tail(fit, Z, 10.0, 1.0, seed=0, max_extrapolation=1000.0)
    assert method == "empirical" and checked.distribution == "empirical"
    assert checked.threshold == 13.0  # E = 300 * 10 / 3600 = 0.83 -> exceeded by 1 run
    assert checked.ci_low <= checked.threshold <= checked.ci_high


def test_cluster_size_counts_windows_per_run_above_the_level():
    z = [np.array([0.0, 3.0, 3.5, 0.1]), np.array([2.9, 0.0, 0.0, 0.0]), np.array([4.0, 4.0, 4.0, 1.0]),
         np.array([0.5, 0.5, 0.5, 0.5])]
    assert cluster_size(z, level=3.0) == pytest.approx((2 + 3) / 2)
    assert cluster_size(z, level=0.4) == pytest.approx((2 + 1 + 4 + 4) / 4)
    assert cluster_size(z, top=0.0) == cluster_size(z, level=0.5)  # at least 5 runs: all 4, level = the lowest peak
    assert cluster_size([np.array([1.0, 1.0])], level=0.5) == 2.0
    with pytest.raises(ParameterError, match="no run reaches it"):
        cluster_size(z, level=10.0)
    with pytest.raises(ParameterError, match="no runs"):
        cluster_size([])


def test_runs_that_repeat_one_run_are_fitted_by_its_windows():
    """A residual no noise reaches, on a path every run repeats: the runs' peaks are one number, nothing
    to fit across runs; that run's windows give the tail (a level above the largest window, not at it)."""
    from scipy import stats

    rng = np.random.default_rng(5)
    R, k, w = 30, 40, 0.25
    one = stats.gumbel_r.rvs(loc=1.0, scale=0.2, size=k, random_state=rng)
    noisy = stats.gumbel_r.rvs(loc=1.0, scale=0.2, size=R * k, random_state=rng)
    peaks = np.column_stack([noisy, noisy, np.tile(one, R), noisy])  # sigma, r_1, r_total_1, r_scaled_1
    cal = calibrate_thresholds(peaks, ["r_total", "r"], counts=[k] * R, n=1, rate_per_hour=1.0, window=w, robot="x", case="y")
    d = cal.detectors["r_total"]
    alone = fit_threshold(one, w, 1.0)
    assert d.thresholds[0] == pytest.approx(alone.threshold, rel=1e-9) and d.thresholds[0] > one.max()
    assert d.scale.window == w and d.cluster_size == 1.0 and d.false_alarms_per_hour == pytest.approx(1.0)
    assert cal.detectors["r"].scale.window == k * w  # the noisy one keeps the runs as blocks
    assert d.method == "repeated" and cal.detectors["r"].method == "gumbel"
    # batches of another size leave differences of 1e-14: still one run repeated
    nudged = peaks.copy()
    nudged[:k, 2] *= 1.0 + 4e-14
    again = calibrate_thresholds(nudged, ["r_total", "any(sigma,r_total)"], counts=[k] * R, n=1, rate_per_hour=1.0, window=w,
                      robot="x", case="y")
    assert again.detectors["r_total"].thresholds[0] == pytest.approx(d.thresholds[0], rel=1e-12)
    assert again.detectors["r_total"].method == "repeated"
    assert again.detectors["any(sigma,r_total)"].method != "repeated"  # sigma differs from run to run
    short = peaks.reshape(R, k, 4)[:, :12].reshape(-1, 4)  # runs of 3 s: 12 windows, too few for a tail
    with pytest.raises(CalibrationError, match="every run gives the same peaks of r_total_1.*only 12"):
        calibrate_thresholds(short, ["r_total"], counts=[12] * R, n=1, rate_per_hour=1.0, window=w, robot="x", case="y")


def test_calibration_file_round_trip_and_files_that_are_not_one(tmp_path):
    from scipy import stats

    rng = np.random.default_rng(2)
    peaks = stats.gumbel_r.rvs(loc=1.0, scale=0.2, size=(30 * 40, 7), random_state=rng)
    cal = calibrate_thresholds(peaks, ["sigma", "r"], counts=[40] * 30, n=2, rate_per_hour=1.0, window=0.25, robot="x", case="y")
    path = tmp_path / "calibration.json"
    cal.write(path)
    back = load_threshold_calibration(path)
    assert (back.runs, back.block, back.windows) == (30, 10.0, 1200)
    for name, d in cal.detectors.items():
        assert back.detectors[name].thresholds == pytest.approx(d.thresholds, rel=1e-15)
        assert back.detectors[name].cluster_size == d.cluster_size
    old = json.loads(path.read_text())
    del old["runs"]  # a file without the runs its thresholds came from
    path.write_text(json.dumps(old))
    with pytest.raises(ParameterError, match="is not a campaign's calibration.json \\(no key 'runs'; .*calibrate again"):
        load_threshold_calibration(path)
    path.write_text("{not json")
    with pytest.raises(ParameterError, match="calibration.json"):
        load_threshold_calibration(path)
    with pytest.raises(ParameterError, match="no such file"):
        load_threshold_calibration(tmp_path / "missing.json")


def test_calibration_refuses_what_the_data_cannot_support():
    peaks = np.ones((30, 4)) + np.linspace(0, 1, 30)[:, None]
    with pytest.raises(CalibrationError, match="0.001/h"):
        calibrate_thresholds(peaks, ["sigma"], counts=[1] * 30, n=1, rate_per_hour=1e-3, window=0.25, robot="x", case="y")
    with pytest.raises(CalibrationError, match="only 5 collision-free runs"):
        calibrate_thresholds(peaks[:10], ["sigma"], counts=[2] * 5, n=1, rate_per_hour=10.0, window=0.25, robot="x", case="y")
    with pytest.raises(ParameterError, match=r"counts\[1\]=20: must be equal to counts\[0\] = 10"):
        calibrate_thresholds(peaks, ["sigma"], counts=[10, 20], n=1, rate_per_hour=1.0, window=0.25, robot="x", case="y")
    with pytest.raises(ParameterError, match=r"counts\[1\]=0: must be a number of windows >= 1"):
        calibrate_thresholds(peaks, ["sigma"], counts=np.array([30, 0], dtype=np.uint8), n=1, rate_per_hour=1.0, window=0.25,
                  robot="x", case="y")
    nan = peaks.copy()
    nan[7, 2] = np.nan
    with pytest.raises(ParameterError, match=r"peaks\[7, r_total_1\]=nan: must be finite"):
        calibrate_thresholds(nan, ["sigma"], counts=np.full(3, 10, dtype=np.int32), n=1, rate_per_hour=1.0, window=0.25,
                  robot="x", case="y")
    with pytest.raises(ParameterError, match="must add up to the 30 windows"):
        calibrate_thresholds(peaks, ["sigma"], counts=[10, 10], n=1, rate_per_hour=1.0, window=0.25, robot="x", case="y")


def test_detectors_and_bad_names():
    assert parse_detector("any(sigma, r)").leaves == ("sigma", "r")
    assert list(parse_detector("r_total").components(3)) == [4, 5, 6]
    assert list(parse_detector("r_scaled").components(3)) == [7, 8, 9]
    assert component_names(2) == ("sigma", "r_1", "r_2", "r_total_1", "r_total_2", "r_scaled_1", "r_scaled_2")
    level = np.array([[2.0, 4.0], [0.5, 1.0]])
    X = component_matrix({"sigma": np.array([-1.0, 2.0]), "r": np.array([[1.0, -2.0], [0.1, 0.3]]),
                          "r_total": np.array([[-3.0, 4.0], [0.0, 0.0]]), "tau_level": level}, 2)
    np.testing.assert_array_equal(X, [[1, 1, 2, 3, 4, 0.5, 0.5], [2, 0.1, 0.3, 0, 0, 0.2, 0.3]])
    with pytest.raises(ParameterError, match="tau_level"):
        component_matrix({"sigma": np.zeros(2), "r": np.zeros((2, 2)), "r_total": np.zeros((2, 2))}, 2)
    for bad in ("foo", "any(sigma)", "all(sigma,r)", "any(sigma,sigma)"):
        with pytest.raises(ParameterError, match="detector"):
            parse_detector(bad)
    with pytest.raises(ParameterError, match="detector"):
        CampaignConfig(detectors=("sigma", "nope"))


def test_chunk_equals_runs_alone_and_twins_share_noise():
    """A chunk's peaks do not depend on the chunking; a twin has the motion and noise of its run."""
    cfg = CampaignConfig(seed=7, **SMALL)
    both = simulate_chunk(cfg, "free", [0, 1])
    alone = simulate_chunk(cfg, "free", [1])
    k = both["counts"][0]
    np.testing.assert_allclose(both["peaks"][k:], alone["peaks"], rtol=1e-9, atol=1e-10)
    assert both["seeds"][1] == alone["seeds"][0] == draw_run(cfg, 1).noise_seed


def test_quiet_mask_leaves_out_contacts_and_settling():
    cfg = CampaignConfig(seed=2, **SMALL)
    d = draw_run(cfg, 0)
    t = np.arange(int(cfg.duration * 1000) + 1) * 1e-3
    q = quiet_mask(t, d.contacts, cfg.settle)
    c = d.contacts[0]
    assert not q[(t > c.start) & (t <= c.end + cfg.settle)].any()
    assert q[t <= c.start].all() and q[t > c.end + cfg.settle].all()


@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory):
    """A real LocalCluster with two worker processes, a few short runs."""
    out = tmp_path_factory.mktemp("camp") / "c"
    cfg = CampaignConfig(seed=11, **SMALL)
    res = run_campaign(cfg, out, scheduler="local", workers=2, progress=False)
    return cfg, out, res


def test_local_cluster_campaign_files_and_numbers(local_campaign):
    cfg, out, res = local_campaign
    assert res.workers == 2
    rows = pd.read_parquet(out / "runs.parquet")
    for col in ("run", "seed", "detector", "threshold", "contact", "link", "magnitude", "profile", "detected",
                "delay", "false_alarms", "quiet_time"):
        assert col in rows.columns
    n_det = len(cfg.detectors)
    assert len(rows) == 2 * cfg.runs * n_det  # one contact per run, and one twin row per detector
    twins = rows[rows["twin"]]
    assert (twins["contact"] == "").all() and twins["detected"].isna().all()
    contacts = rows[~rows["twin"]]
    missed = contacts[~contacts["detected"].astype(bool)]
    assert missed["delay"].isna().all()
    hit = contacts[contacts["detected"].astype(bool)]
    assert (hit["delay"] > 0).all() and (hit["delay"] <= hit["end"] - hit["start"] + cfg.detect_after).all()
    assert (hit["peak"] > 1.0).all() and (missed["peak"] <= 1.0).all()
    # quiet time: the twins' whole windows, and the contact runs' windows away from the contact
    assert twins.groupby("detector")["quiet_time"].sum().iloc[0] == pytest.approx(cfg.runs * 20 * cfg.window)
    cal = json.loads((out / "calibration.json").read_text())
    assert cal["target_false_alarms_per_hour"] == 50.0
    assert set(cal["detectors"]) == set(cfg.detectors)
    assert len(cal["detectors"]["r"]["threshold"]) == 3 and isinstance(cal["detectors"]["sigma"]["threshold"], float)
    lo, hi = cal["detectors"]["sigma"]["ci"]
    assert lo < cal["detectors"]["sigma"]["threshold"] < hi
    for name in ("roc.png", "delays.png", "summary.md"):
        assert (out / name).stat().st_size > 1000
    table = summarize(rows)
    assert set(table["detector"]) == set(cfg.detectors)
    curve = roc(rows)
    for _, g in curve.groupby("detector"):
        assert np.all(np.diff(g["detection_probability"]) <= 1e-12)  # fewer detections as thresholds grow
        assert np.all(np.diff(g["false_alarms_per_hour"]) <= 1e-12)


def test_same_campaign_regardless_of_workers_and_chunks(local_campaign, tmp_path):
    cfg, out, res = local_campaign
    other = run_campaign(CampaignConfig(seed=11, **{**SMALL, "chunk": 3}), tmp_path / "sync", scheduler="sync",
                         progress=False, outputs=False)
    a = res.rows.drop(columns=["window_peaks", "threshold"])
    b = other.rows.drop(columns=["window_peaks", "threshold"])
    pd.testing.assert_frame_equal(a, b, rtol=1e-9)
    for k, v in res.calibration.detectors.items():
        np.testing.assert_allclose(v.thresholds, other.calibration.detectors[k].thresholds, rtol=1e-9)


def test_resume_runs_only_missing_chunks(local_campaign, tmp_path):
    cfg = CampaignConfig(seed=11, **SMALL)
    out = tmp_path / "r"
    first = run_campaign(cfg, out, scheduler="sync", progress=False, outputs=False)
    (out / "runs.parquet" / "contact-00001.parquet").unlink()  # an interrupted campaign: one chunk missing
    again = run_campaign(cfg, out, scheduler="sync", progress=False, outputs=False)
    assert again.simulated_seconds == pytest.approx(len(chunks(cfg)[1]) * cfg.duration)
    pd.testing.assert_frame_equal(first.rows, again.rows)
    with pytest.raises(ParameterError, match="another campaign"):
        run_campaign(CampaignConfig(seed=12, **SMALL), out, scheduler="sync", progress=False)


def test_held_out_calibration_and_wrong_calibration(local_campaign, tmp_path):
    cfg, out, _ = local_campaign
    held = CampaignConfig(seed=99, contacts="none", **{**SMALL, "runs": 2})
    res = run_campaign(held, tmp_path / "h", calibration=out / "calibration.json", scheduler="sync", progress=False)
    assert (res.rows["contact"] == "").all() and len(res.rows) == 2 * len(cfg.detectors)
    assert load_threshold_calibration(tmp_path / "h" / "calibration.json").detectors["r"].thresholds == pytest.approx(
        load_threshold_calibration(out / "calibration.json").detectors["r"].thresholds)
    with pytest.raises(ParameterError, match="case 'torque-noise', not 'ideal'"):
        run_campaign(CampaignConfig(case="ideal", **SMALL), tmp_path / "x", calibration=out / "calibration.json",
                     scheduler="sync", progress=False)
    assert not (tmp_path / "x").exists()


def test_cli_held_out_check_prints_false_alarms_and_no_empty_rates(local_campaign, tmp_path, capsys):
    cfg, out, _ = local_campaign
    args = ["campaign", "--runs", "2", "--duration", "5", "--seed", "99", "--contacts", "none", "--quiet",
            "--scheduler", "sync", "--calibration", str(out / "calibration.json"), "--out", str(tmp_path / "h")]
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [x for x in lines if x.split()[0] in cfg.detectors]
    assert len(rows) == len(cfg.detectors)
    assert all("false alarms" in x and "in 0.00278 h" in x and "nan" not in x and "detected" not in x for x in rows)
    assert lines[-1].startswith("simulated 10 s")


def test_runs_that_cannot_be_calibrated_are_refused_before_any_run(tmp_path):
    """The report's path in every run, runs of 3 s: the total momentum residual (no torque sensor in it)
    would repeat one run's 12 windows, too few for a tail: refused before anything is simulated or made."""
    cfg = CampaignConfig(seed=4, **{**SMALL, "duration": 3.0})
    with pytest.raises(CalibrationError, match="the runs follow one path.*only 12 collision-free windows"):
        run_campaign(cfg, tmp_path / "c", scheduler="sync", progress=False)
    assert not (tmp_path / "c").exists()
    # random motions never repeat: runs of 3 s are enough there
    from elasticjoint.campaigns.runner import preflight

    assert preflight(CampaignConfig(seed=4, motion="random", **{**SMALL, "duration": 3.0}), None) is None


def test_cli_bad_input_leaves_nothing(tmp_path, capsys):
    d = tmp_path / "bad"
    assert main(["campaign", "--runs", "2", "--duration", "3", "--out", str(d), "--detector", "sigmaa", "--quiet"]) == 2
    assert "sigmaa" in capsys.readouterr().err
    assert main(["campaign", "--runs", "20", "--duration", "3", "--out", str(d), "--quiet",
                 "--target-false-alarms-per-hour", "0.001"]) == 2
    assert "0.001" in capsys.readouterr().err
    assert main(["campaign", "--runs", "2", "--duration", "3", "--out", str(d), "--quiet"]) == 2
    assert "only 2 collision-free runs" in capsys.readouterr().err
    assert main(["campaign", "--runs", "20", "--duration", "5", "--out", str(d), "--quiet",
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "tcp://127.0.0.1:9" in capsys.readouterr().err
    assert not d.exists()
