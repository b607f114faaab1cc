"""Properties over random bad inputs: refused samples leave a monitor as if unseen, corrupted logs are
refused with the package's errors or read as written, sidecar values are refused naming the key or
loaded as written.

Every test draws its examples from a fixed seed (``derandomize=True``): a run repeats the last.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import elasticjoint as ej
from elasticjoint.errors import ElasticJointError, MeasurementError, ModelError, ParameterError
from elasticjoint.logs.reader import LogReader
from elasticjoint.model.sidecar import DEFAULT_COULOMB_VELOCITY, PARAMETER_NAMES, load_sidecar
from elasticjoint.monitors import EnergyResidual, MomentumResidual
from elasticjoint.simulation.result import SimulationResult, read_log

FAST = settings(
    max_examples=100, derandomize=True, database=None, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
FIELDS = ("q", "dq", "theta", "dtheta", "tau_J")


# ================================================================== monitors
ROBOT = ej.load_robot("elbow3r")
MONITORS = {
    "energy": lambda: EnergyResidual(ROBOT, friction=0.8),
    "momentum-link": lambda: MomentumResidual(ROBOT, variant="link"),
    "momentum-total": lambda: MomentumResidual(ROBOT, variant="total", friction=0.8),
}


def _runs() -> list[ej.SimulationResult]:
    """Two 30 ms runs under different constant torques: the valid samples (a batch has one row of each)."""
    start = ROBOT.equilibrium_state(np.array([0.3, -0.5, 0.9]))
    return [ej.simulate(ROBOT, 0.03, start, tau_m=tau) for tau in (np.array([4.0, -2.0, 1.0]), np.array([-3.0, 5.0, 0.5]))]


RUNS = _runs()
SAMPLES = RUNS[0].t.size


def _sample(k: int, rows: int | None) -> tuple[float, ej.Measurement, np.ndarray]:
    """Valid sample ``k``: (t, measurement, the torque held over the interval ending at t)."""
    runs = RUNS[:1] if rows is None else RUNS[:rows]

    def pick(name: str, i: int) -> np.ndarray:
        arr = [np.array(getattr(r, name)[i]) for r in runs]
        return arr[0] if rows is None else np.stack(arr)

    tau = pick("tau_m", k - 1) if k > 0 else np.zeros(3) if rows is None else np.zeros((rows, 3))
    return float(RUNS[0].t[k]), ej.Measurement(float(RUNS[0].t[k]), *(pick(f, k) for f in FIELDS)), tau


#: the ways to spoil a valid sample
BAD_KINDS = ("nan", "inf", "overflow", "shape", "time back", "time nan", "time text")

bad_sample = st.tuples(
    st.sampled_from(BAD_KINDS),
    st.sampled_from((*FIELDS, "tau_m")),
    st.integers(0, 2),
    st.floats(1e160, 1e300),
    st.floats(0.0, 0.01),
)
#: a sequence of steps: True = the next valid sample, a tuple = a spoilt one
steps = st.lists(st.one_of(st.just(True), bad_sample), min_size=1, max_size=40)


def _spoil(bad: tuple, t: float, m: ej.Measurement, tau: np.ndarray, last_t: float | None):
    """The sample (t, m, tau) spoilt as ``bad`` says."""
    kind, field, j, big, back = bad
    values = {f: np.array(getattr(m, f)) for f in FIELDS}
    values["tau_m"] = np.array(tau)
    if kind in ("nan", "inf"):
        values[field][..., j] = np.nan if kind == "nan" else -np.inf
    elif kind == "overflow":  # finite, but dq^T M dq and C(q, dq)^T dq overflow
        values["dq"] = np.full_like(values["dq"], big)
    elif kind == "shape":
        arr = values[field]
        values[field] = arr[..., :j] if j < 2 else np.concatenate([arr, arr[..., :1]], axis=-1)
    elif kind == "time back":
        t = math.nan if last_t is None else last_t - back  # back = 0: the same time again (none yet: NaN)
    elif kind == "time nan":
        t = math.nan
    else:
        t = "0.5"
    return t, ej.Measurement(t, *(values[f] for f in FIELDS)), values["tau_m"]


def _equal_states(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if a[key] is None or b[key] is None:
            assert a[key] is None and b[key] is None, key
        else:
            np.testing.assert_array_equal(np.asarray(a[key]), np.asarray(b[key]), err_msg=key)


@pytest.mark.parametrize("rows", [None, 2], ids=["single", "batch"])
@pytest.mark.parametrize("kind", list(MONITORS))
@FAST
@given(sequence=steps)
def test_refused_samples_leave_a_monitor_as_if_unseen(kind, rows, sequence):
    mon, ref = MONITORS[kind](), MONITORS[kind]()
    k, refused, last_t = 0, 0, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's overflow warnings on the spoilt samples
        for step in sequence:
            if k == SAMPLES:
                break
            t, m, tau = _sample(k, rows)
            if step is True:
                out, want = mon.update(t, m, tau), ref.update(t, m, tau)
                assert np.all(np.isfinite(out))
                np.testing.assert_array_equal(out, want)
                k, last_t = k + 1, t
            else:
                before = mon.snapshot()
                bt, bm, btau = _spoil(step, t, m, tau, last_t)
                with pytest.raises(MeasurementError):
                    mon.update(bt, bm, btau)
                refused += 1
                _equal_states(mon.snapshot(), before)
    _equal_states(mon.snapshot(), ref.snapshot())
    if k < SAMPLES:  # and it goes on as the monitor that never saw them
        t, m, tau = _sample(k, rows)
        np.testing.assert_array_equal(mon.update(t, m, tau), ref.update(t, m, tau))


# ================================================================== run logs
def _run_log() -> SimulationResult:
    res = ej.simulate(ROBOT, 0.012, ROBOT.equilibrium_state(np.array([0.3, -0.5, 0.9])), tau_m=np.array([4.0, -2.0, 1.0]),
                      monitors=[EnergyResidual(ROBOT)])
    return res


RUN_LOG = _run_log()


def _columns(res: SimulationResult) -> dict[str, np.ndarray]:
    return {name: np.asarray(arr, dtype=float) for name, arr in res.column_arrays().items()}


def _assert_read_as(res: SimulationResult, expected: dict[str, np.ndarray]) -> None:
    got = _columns(res)
    assert list(got) == list(expected)
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


corruption = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0)),
    st.tuples(st.just("text"), st.floats(0.0, 1.0), st.integers(0, 10**6), st.sampled_from(["abc", "1.0.0", "--", "x1"])),
    st.tuples(st.just("header twice"), st.floats(0.0, 1.0)),
    st.tuples(st.just("row removed"), st.floats(0.0, 1.0)),
    st.tuples(st.just("renamed"), st.integers(0, 10**6), st.sampled_from(["t", "time", "q_9", "zz", "sigma", "q_1"])),
)


def _corrupt_csv(text: str, how: tuple, original: dict[str, np.ndarray]) -> tuple[str, dict[str, np.ndarray] | None]:
    """The corrupted text, and what a read must give if it does not refuse the file (None: it must refuse)."""
    lines = text.splitlines(keepends=True)
    header, body = lines[0], lines[1:]
    names = list(original)
    rows = len(body)
    kind = how[0]

    def keep(idx) -> dict[str, np.ndarray]:
        return {name: arr[idx] for name, arr in original.items()}

    if kind == "truncate":
        cut = int(how[1] * len(text))
        out = text[:cut]
        if cut > len(header) and out.endswith("\n"):  # at a line end: the first rows, complete
            return out, keep(slice(0, out.count("\n") - 1))
        return out, None
    if kind == "text":
        i = min(int(how[1] * rows), rows - 1)
        fields = body[i].rstrip("\n").split(",")
        fields[how[2] % len(fields)] = how[3]
        body[i] = ",".join(fields) + "\n"
        return header + "".join(body), None
    if kind == "header twice":
        i = min(int(how[1] * (rows + 1)), rows)
        return header + "".join(body[:i]) + header + "".join(body[i:]), None
    if kind == "row removed":
        i = min(int(how[1] * rows), rows - 1)
        return header + "".join(body[:i] + body[i + 1 :]), keep(np.r_[0:i, i + 1 : rows])
    # renamed
    j = how[1] % len(names)
    old, new = names[j], how[2]
    quoted = [f'"{n}"' for n in names]
    assert header.rstrip("\n").split(",") == quoted
    quoted[j] = f'"{new}"'
    out = header.replace(header, ",".join(quoted) + "\n") + "".join(body)
    if new == old:
        return out, original
    return out, None  # a state column lost, or a name twice: refused (others, as below)


@FAST
@given(how=corruption)
def test_a_corrupted_run_log_is_refused_or_read_as_written(how, tmp_path):
    original = _columns(RUN_LOG)
    path = RUN_LOG.to_csv(tmp_path / "run.csv")
    text, expected = _corrupt_csv(path.read_text(), how, original)
    renamed_further = how[0] == "renamed" and list(original)[how[1] % len(original)] == "sigma" and how[2] not in original
    if renamed_further:  # a further column under another name: the same log, one column renamed
        expected = {(how[2] if name == "sigma" else name): arr for name, arr in original.items()}
    path.write_text(text)
    for reader in (SimulationResult.read_csv, read_log):
        try:
            res = reader(path)
        except ElasticJointError as exc:
            assert str(path) in str(exc)
            continue
        assert expected is not None, f"{how}: read without an error"
        _assert_read_as(res, expected)


@FAST
@given(
    how=st.one_of(
        st.tuples(st.just("truncate"), st.floats(0.0, 0.9999)),
        st.tuples(st.just("header"), st.sampled_from(["not json", '{"format": "other"}', "[]"])),
        st.tuples(st.just("renamed"), st.integers(0, 10**6)),
    )
)
def test_a_corrupted_parquet_log_is_refused_or_read_as_written(how, tmp_path):
    import pyarrow.parquet as pq

    path = RUN_LOG.to_parquet(tmp_path / "run.parquet")
    data = path.read_bytes()
    if how[0] == "truncate":
        path.write_bytes(data[: int(how[1] * len(data))])
    else:
        table = pq.read_table(path)
        if how[0] == "header":
            table = table.replace_schema_metadata({b"elasticjoint": how[1].encode()})
        else:
            names = table.column_names
            j = how[1] % len(names)
            renamed = table.rename_columns([f"{n}_renamed" if i == j else n for i, n in enumerate(names)])
            table = renamed.replace_schema_metadata(table.schema.metadata)  # the header still names it
        pq.write_table(table, path)
    with pytest.raises(ElasticJointError) as err:
        read_log(path)
    assert str(path) in str(err.value)


# ================================================================== robot logs
def _robot_log() -> pd.DataFrame:
    t = np.arange(30) * 1e-3
    cols = {"t": t}
    for s in ("q", "dq", "tau_J"):
        for j in (1, 2):
            cols[f"{s}_{j}"] = np.round(np.sin(t * 40.0 * j) + (0.5 if s == "tau_J" else 0.0), 6)
    return pd.DataFrame(cols)


ROBOT_LOG = _robot_log()
LOG_NAMES = list(ROBOT_LOG.columns)


def _read_robot_log(path: Path) -> tuple[dict[str, np.ndarray], LogReader]:
    reader = LogReader(path, 2, chunk_rows=7)
    chunks = list(reader.chunks())
    got = {"t": np.concatenate([np.empty(0)] + [c.t for c in chunks])}
    for s in ("q", "dq", "tau_J"):
        got[s] = np.concatenate([np.empty((0, 2))] + [c.signals[s] for c in chunks])
    got["row"] = np.concatenate([np.empty(0, int)] + [c.row for c in chunks])
    return got, reader


@FAST
@given(how=corruption)
def test_a_corrupted_robot_log_is_refused_or_read_as_written(how, tmp_path):
    """LogReader: a LogError, or the written samples; a row it cannot read (a text field, the header
    again, a row cut short) is dropped and reported as a NaN row, never read as other numbers."""
    path = tmp_path / "robot.csv"
    ROBOT_LOG.to_csv(path, index=False)
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    rows = len(lines) - 1
    kind = how[0]
    written = np.arange(rows)  # the rows (0-based) whose samples must come back as written
    reported: set[int] = set()  # rows that must be dropped and reported
    if kind == "truncate":
        cut = int(how[1] * len(text))
        text = text[:cut]
        complete = text.count("\n") - 1
        written = np.arange(max(complete, 0))
        if not text.endswith("\n") and complete >= 0:
            reported = {complete}  # a last row cut short (if it is read at all)
    elif kind == "text":
        i = min(int(how[1] * rows), rows - 1)
        fields = lines[1 + i].rstrip("\n").split(",")
        fields[how[2] % len(fields)] = how[3]
        lines[1 + i] = ",".join(fields) + "\n"
        text = "".join(lines)
        written, reported = np.delete(written, i), {i}
    elif kind == "header twice":
        i = min(int(how[1] * (rows + 1)), rows)
        text = "".join(lines[: 1 + i] + lines[:1] + lines[1 + i :])
        written, reported = written, {i}
        written_rows = np.r_[np.arange(i), np.arange(i, rows) + 1]  # file rows (0-based) after the insert
    elif kind == "row removed":
        i = min(int(how[1] * rows), rows - 1)
        text = "".join(lines[: 1 + i] + lines[2 + i :])
        written = np.delete(written, i)
    else:
        j = how[1] % len(LOG_NAMES)
        names = list(LOG_NAMES)
        names[j] = how[2]
        text = ",".join(names) + "\n" + "".join(lines[1:])
    path.write_text(text)
    try:
        got, reader = _read_robot_log(path)
    except ElasticJointError as exc:
        assert str(path) in str(exc)
        return
    renamed_ok = kind == "renamed" and (how[2] == LOG_NAMES[how[1] % len(LOG_NAMES)] or (LOG_NAMES[how[1] % len(LOG_NAMES)] == "t" and how[2] == "time"))
    assert kind != "renamed" or renamed_ok, f"{how}: read without an error"
    expect = ROBOT_LOG.iloc[written]
    np.testing.assert_array_equal(got["t"], expect["t"].to_numpy())
    for s in ("q", "dq", "tau_J"):
        np.testing.assert_array_equal(got[s], expect[[f"{s}_1", f"{s}_2"]].to_numpy())
    if kind == "header twice":
        np.testing.assert_array_equal(got["row"], written_rows[written] + 1)
    nan_rows = {g.row - 1 for g in reader.scan.gaps if g.kind == "nan"}
    assert nan_rows == reported or (kind == "truncate" and not nan_rows and reported and len(got["t"]) == len(written))


# ================================================================== sidecars
POSITIVE = {"motor_inertia", "stiffness", "coulomb_velocity", "torque_limit"}
SPEC_DEFAULTS = {"damping": 0.0, "viscous": 0.0, "coulomb": 0.0, "coulomb_velocity": DEFAULT_COULOMB_VELOCITY,
                 "link_viscous": 0.0, "link_coulomb": 0.0, "torque_limit": math.inf}

valid = st.one_of(st.floats(1e-6, 1e6), st.integers(1, 1000))  # for every key
invalid = st.one_of(
    st.floats(-1e3, 0.0),  # negative or zero
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.text(alphabet="abc12", min_size=0, max_size=3),
    st.booleans(),
    st.lists(st.floats(0.0, 1.0), max_size=2),
)
value = st.one_of(valid, valid, valid, valid, invalid)  # four in five valid: some files load
OPTIONAL = [k for k in PARAMETER_NAMES if k not in ("motor_inertia", "stiffness")]
joint_table = st.one_of(
    st.fixed_dictionaries({"motor_inertia": value, "stiffness": value}, optional={k: value for k in OPTIONAL}),
    st.dictionaries(st.sampled_from([*PARAMETER_NAMES, "stifness", "mass"]), value, max_size=4),  # keys missing, unknown
)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(_toml(v) for v in value) + "]"


def _bad(key: str, v) -> bool:
    if key not in PARAMETER_NAMES:
        return True
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return True
    return v <= 0 if key in POSITIVE else v < 0


@settings(FAST, max_examples=300)  # reading a small file: cheap, and most draws have a bad value
@given(
    defaults=st.one_of(st.none(), joint_table),
    joints=st.dictionaries(st.sampled_from(["j1", "j2", "j3"]), joint_table, min_size=1, max_size=3),
    gravity=st.one_of(
        st.none(),
        st.lists(st.floats(-20, 20), min_size=3, max_size=3),
        st.lists(st.one_of(st.floats(-20, 20), st.just(math.nan), st.just("g")), min_size=2, max_size=4),
    ),
)
def test_a_sidecar_is_refused_naming_the_key_or_loaded_as_written(defaults, joints, gravity, tmp_path):
    text = '[robot]\nurdf = "arm.urdf"\n'
    if gravity is not None:
        text += f"gravity = {_toml(gravity)}\n"
    for title, table in ([("defaults", defaults)] if defaults is not None else []) + [(f"joints.{j}", t) for j, t in joints.items()]:
        text += f"\n[{title}]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in table.items())
    path = tmp_path / "arm.toml"
    path.write_text(text)

    bad = set()
    if gravity is not None:
        if len(gravity) != 3:
            bad.add("robot.gravity")
        bad |= {f"robot.gravity[{i}]" for i, g in enumerate(gravity) if not isinstance(g, float) or math.isnan(g)}
    for prefix, table in ([("defaults.", defaults)] if defaults is not None else []) + [(f"joints.{j}.", t) for j, t in joints.items()]:
        bad |= {f"{prefix}{k}" for k, v in table.items() if _bad(k, v)}
    for j, table in joints.items():
        for key in ("motor_inertia", "stiffness"):
            if key not in table and key not in (defaults or {}):
                bad.add(f"joints.{j}.{key}")
    try:
        sidecar = load_sidecar(path)
    except (ParameterError, ModelError) as exc:
        assert isinstance(exc, ParameterError), exc  # every drawn file has [robot] urdf and a joint
        assert exc.name in bad, f"{exc.name!r} refused; bad: {sorted(bad)}"
        assert exc.name in str(exc) and str(path) in str(exc)
        return
    assert not bad, f"loaded although {sorted(bad)} are bad"
    assert sidecar.gravity == (tuple(gravity) if gravity is not None else (0.0, 0.0, -9.81))
    assert list(sidecar.joints) == list(joints)
    for j, table in joints.items():
        want = {**SPEC_DEFAULTS, **(defaults or {}), **table}
        got = sidecar.joints[j]
        for key in PARAMETER_NAMES:
            assert getattr(got, key) == float(want[key]), (j, key)


# ------------------------------------------------------------------ campaign calibration
@settings(FAST, max_examples=6)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(1e-3, 1e3), spread=st.floats(0.0, 0.6))
def test_campaign_thresholds_scale_with_the_peaks_and_ignore_the_order_of_runs(seed, scale, spread):
    """calibrate: peaks times c give thresholds times c; the runs in another order give the same thresholds
    (the runs are exchangeable samples); the fitted rate is the target's unless the level is an order statistic."""
    from scipy import stats

    from elasticjoint.campaigns import calibrate_thresholds

    rng = np.random.default_rng(seed)
    R, k, n = 40, 20, 1
    s = np.repeat(np.exp(spread * rng.standard_normal(R)), k)
    peaks = np.column_stack([stats.gumbel_r.rvs(loc=s * (1 + c), scale=0.2 * s, random_state=rng) for c in range(4)])
    kw = dict(counts=[k] * R, n=n, rate_per_hour=1.0, window=0.25, robot="x", case="y")
    base = calibrate_thresholds(peaks, ["sigma", "r", "any(sigma,r)"], **kw)
    scaled = calibrate_thresholds(scale * peaks, ["sigma", "r", "any(sigma,r)"], **kw)
    order = rng.permutation(R)
    shuffled = calibrate_thresholds(peaks.reshape(R, k, 4)[order].reshape(-1, 4), ["sigma", "r", "any(sigma,r)"], **kw)
    for name, d in base.detectors.items():
        np.testing.assert_allclose(scaled.detectors[name].thresholds, scale * np.asarray(d.thresholds), rtol=1e-5)
        np.testing.assert_allclose(shuffled.detectors[name].thresholds, d.thresholds, rtol=1e-9)
        assert shuffled.detectors[name].cluster_size == d.cluster_size
        if d.method != "empirical":
            assert d.false_alarms_per_hour == pytest.approx(1.0, rel=1e-6)
