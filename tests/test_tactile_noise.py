"""The tactile noise pipeline: each stage matches its parameters; seeding, presets, pickling."""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable

import numpy as np
import pytest

from reflex_envs.sensors import (
    PHI_RANGE_RAD,
    PRESETS,
    THETA_RANGE_RAD,
    ContactProbability,
    Dropout,
    FalsePositive,
    ForceNoise,
    Latency,
    LocationNoise,
    MinForce,
    SampleHold,
    StageSpec,
    TactileNoise,
    TactileReading,
    TactileSensor,
    angles_from_point,
    make_tactile_noise,
    point_from_angles,
)

RADIUS = 0.01
DT = 0.005
"""Control step [s] (200 Hz)."""
N = 20_000
"""Calls for the statistical tests."""


def pressed(normal_force: float = 2.0, tangential: float = 0.3) -> TactileReading:
    """Fingertip 1 pressed at an off-centre point; fingertip 2 without contact."""
    reading = TactileReading.no_contact()
    u = np.array([0.3, -0.2, 0.9])
    u /= np.linalg.norm(u)
    tangent = np.cross(u, [1.0, 0.0, 0.0])
    tangent /= np.linalg.norm(tangent)
    reading.prob[0] = 1.0
    reading.point[0] = RADIUS * u
    reading.force[0] = -normal_force * u + tangential * tangent
    return reading


def sensor_of(*stages: StageSpec, seed: int = 0) -> TactileSensor:
    sensor = TactileSensor(TactileNoise(stages), RADIUS)
    sensor.reset(np.random.default_rng(seed))
    return sensor


def run(sensor: TactileSensor, reading: TactileReading, calls: int) -> list[TactileReading]:
    return [sensor(reading, k * DT) for k in range(calls)]


def stacked(readings: list[TactileReading], field: str) -> np.ndarray:
    return np.stack([getattr(r, field) for r in readings])


def random_readings(calls: int, seed: int = 7) -> list[TactileReading]:
    """Contacts that come and go, with varying points and forces."""
    rng = np.random.default_rng(seed)
    readings = []
    for _ in range(calls):
        reading = TactileReading.no_contact()
        for tip in range(2):
            if rng.random() < 0.7:
                u = rng.standard_normal(3)
                u /= np.linalg.norm(u)
                reading.prob[tip] = 1.0
                reading.point[tip] = RADIUS * u
                reading.force[tip] = -rng.uniform(0.0, 4.0) * u + 0.2 * rng.standard_normal(3)
        readings.append(reading)
    return readings


def assert_same(a: TactileReading, b: TactileReading) -> None:
    for field in ("prob", "point", "force"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


# --- the reading and the sensing area ---------------------------------------------------------


def test_reading_helpers() -> None:
    reading = pressed(normal_force=2.0)
    np.testing.assert_allclose(reading.normal_force, [2.0, 0.0])
    np.testing.assert_array_equal(reading.has_contact, [True, False])
    copy = reading.copy()
    copy.force[0] = 0.0
    assert reading.force[0, 2] != 0.0
    pulled = pressed(normal_force=-1.0)  # force pointing out of the sphere
    assert pulled.normal_force[0] == pytest.approx(-1.0)


def test_sensing_area_angles() -> None:
    np.testing.assert_allclose(point_from_angles(0.0, -np.pi / 4, RADIUS), [0.0, 0.0, RADIUS])
    np.testing.assert_allclose(
        point_from_angles(0.0, np.pi / 4, RADIUS), [RADIUS, 0, 0], atol=1e-18
    )
    np.testing.assert_allclose(point_from_angles(np.pi / 4, -np.pi / 4, RADIUS)[1], RADIUS / 2**0.5)
    rng = np.random.default_rng(0)
    theta = rng.uniform(*THETA_RANGE_RAD, 100)
    phi = rng.uniform(*PHI_RANGE_RAD, 100)
    points = point_from_angles(theta, phi, RADIUS)
    np.testing.assert_allclose(np.linalg.norm(points, axis=1), RADIUS)
    theta_back, phi_back = angles_from_point(points)
    np.testing.assert_allclose(theta_back, theta, atol=1e-12)
    np.testing.assert_allclose(phi_back, phi, atol=1e-12)


# --- each stage against its parameters --------------------------------------------------------


def test_location_noise_angle_has_the_given_std_and_stays_on_the_sphere() -> None:
    std = np.radians(3.0)
    reading = pressed()
    out = run(sensor_of(LocationNoise(std)), reading, N)
    points = stacked(out, "point")
    np.testing.assert_allclose(np.linalg.norm(points[:, 0], axis=1), RADIUS, rtol=1e-12)
    cos = points[:, 0] @ reading.point[0] / RADIUS**2
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    assert np.sqrt(np.mean(angle**2)) == pytest.approx(std, rel=0.03)
    # Unbiased: the mean reported point is along the true one.
    mean = points[:, 0].mean(axis=0)
    assert np.degrees(np.arccos(mean @ reading.point[0] / np.linalg.norm(mean) / RADIUS)) < 0.1
    np.testing.assert_array_equal(points[:, 1], 0.0)
    np.testing.assert_array_equal(stacked(out, "force"), np.broadcast_to(reading.force, (N, 2, 3)))


def test_force_noise_has_the_given_std_on_every_component() -> None:
    std = 0.2
    reading = pressed()
    error = stacked(run(sensor_of(ForceNoise(std)), reading, N), "force") - reading.force
    np.testing.assert_allclose(error.std(axis=0), std, rtol=0.03)
    np.testing.assert_allclose(error.mean(axis=0), 0.0, atol=4 * std / math.sqrt(N))


def test_dropout_rate_and_lost_samples_are_empty() -> None:
    p = 0.1
    out = run(sensor_of(Dropout(p)), pressed(), N)
    lost = stacked(out, "prob")[:, 0] == 0.0
    assert lost.mean() == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / N))
    np.testing.assert_array_equal(stacked(out, "force")[lost, 0], 0.0)
    np.testing.assert_array_equal(stacked(out, "point")[lost, 0], 0.0)


def test_false_positive_rate_location_and_force() -> None:
    rate, force = 0.05, 0.7
    reading = pressed()
    out = run(sensor_of(FalsePositive(rate, force_newton=force)), reading, N)
    ghost = stacked(out, "prob")[:, 1] == 1.0
    assert ghost.mean() == pytest.approx(rate, abs=4 * math.sqrt(rate * (1 - rate) / N))
    points = stacked(out, "point")[ghost, 1]
    np.testing.assert_allclose(np.linalg.norm(points, axis=1), RADIUS)
    theta, phi = angles_from_point(points)
    assert np.all((theta >= THETA_RANGE_RAD[0]) & (theta <= THETA_RANGE_RAD[1]))
    assert np.all((phi >= PHI_RANGE_RAD[0]) & (phi <= PHI_RANGE_RAD[1]))
    np.testing.assert_allclose(
        [r.normal_force[1] for r, g in zip(out, ghost, strict=True) if g], force
    )
    # Both ends of the area are reached; a fingertip in contact is never replaced.
    assert np.ptp(theta) > 1.4 and np.ptp(phi) > 2.9
    for r in out:
        np.testing.assert_array_equal(r.point[0], reading.point[0])


def test_min_force_threshold() -> None:
    sensor = sensor_of(MinForce(0.5))
    assert_same(sensor(pressed(normal_force=0.5), 0.0), pressed(normal_force=0.5))
    below = sensor(pressed(normal_force=0.49), DT)
    assert_same(below, TactileReading.no_contact())


def test_contact_probability_is_logistic_in_normal_force() -> None:
    sensor = sensor_of(ContactProbability(force_50_newton=1.0, width_newton=0.2))
    for k, (force, expected) in enumerate([(1.0, 0.5), (1.2, 1 / (1 + math.e**-1)), (0.0, 0.0)]):
        reading = sensor(pressed(normal_force=force), k * DT)
        assert reading.prob[0] == pytest.approx(1 / (1 + math.exp(-(force - 1.0) / 0.2)))
        assert reading.prob[0] == pytest.approx(expected, abs=0.01)
        assert reading.prob[1] == 0.0  # no contact point, no probability


def test_contact_probability_noise_has_the_given_logit_std() -> None:
    spec = ContactProbability(force_50_newton=1.0, width_newton=0.2, logit_std=0.5)
    prob = stacked(run(sensor_of(spec), pressed(normal_force=1.1), N), "prob")[:, 0]
    logit = np.log(prob / (1 - prob))
    assert logit.mean() == pytest.approx(0.5, abs=0.02)
    assert logit.std() == pytest.approx(0.5, rel=0.03)


def _indexed(k: int) -> TactileReading:
    """A reading that carries its call index k in force[0, 0]."""
    reading = pressed()
    reading.force[0, 0] = k
    return reading


def _outputs(sensor: TactileSensor, calls: int, times: Callable[[int], float]) -> list[float]:
    return [float(sensor(_indexed(k), times(k)).force[0, 0]) for k in range(calls)]


def _mujoco_time(k: int) -> float:
    """data.time after k control steps of five 1 ms physics steps (accumulated rounding)."""
    t = 0.0
    for _ in range(5 * k):
        t += 0.001
    return t


def test_sample_hold_100hz_changes_every_other_200hz_call() -> None:
    out = _outputs(sensor_of(SampleHold(100.0)), 12, _mujoco_time)
    assert out == [0, 0, 2, 2, 4, 4, 6, 6, 8, 8, 10, 10]
    assert _outputs(sensor_of(SampleHold(200.0)), 12, _mujoco_time) == list(range(12))


@pytest.mark.parametrize("samples", [0, 1, 3])
def test_latency_delays_by_whole_samples(samples: int) -> None:
    sensor = sensor_of(SampleHold(200.0), Latency(samples, 200.0))
    readings = [sensor(_indexed(k), _mujoco_time(k)) for k in range(10)]
    for k, reading in enumerate(readings):
        if k < samples:
            assert_same(reading, TactileReading.no_contact())
        else:
            assert reading.force[0, 0] == k - samples


def test_latency_at_100hz_counts_sensor_samples() -> None:
    # Sample s is taken at call 2s and comes out 2 samples (20 ms, 4 calls) later.
    sensor = sensor_of(SampleHold(100.0), Latency(2, 100.0))
    out = [sensor(_indexed(k), _mujoco_time(k)) for k in range(16)]
    for reading in out[:4]:
        assert_same(reading, TactileReading.no_contact())
    assert [r.force[0, 0] for r in out[4:]] == [2 * (k // 2) - 4 for k in range(4, 16)]


def test_time_running_backward_is_an_error_until_reset() -> None:
    sensor = sensor_of(SampleHold(200.0))
    sensor(pressed(), 1.0)
    with pytest.raises(ValueError, match="backward"):
        sensor(pressed(), 0.5)
    sensor.reset(np.random.default_rng(0))
    sensor(pressed(), 0.0)


# --- presets, seeding, immutability, pickling -------------------------------------------------


def test_presets_exist_and_build() -> None:
    assert set(PRESETS) == {"none", "paper", "harsh"}
    for name in PRESETS:
        sensor = TactileSensor(name, RADIUS)
        sensor.reset(np.random.default_rng(0))
        out = [sensor(r, k * DT) for k, r in enumerate(random_readings(50))]
        assert all(np.all((r.prob >= 0) & (r.prob <= 1)) for r in out)
        for r in out:
            norms = np.linalg.norm(r.point, axis=1)
            np.testing.assert_allclose(norms[r.has_contact], RADIUS)


def test_none_preset_is_the_ideal_reading() -> None:
    sensor = sensor_of(*PRESETS["none"].stages)
    for k, reading in enumerate(random_readings(50)):
        assert_same(sensor(reading, k * DT), reading)


def test_paper_preset_drops_light_contacts() -> None:
    sensor = sensor_of(*PRESETS["paper"].stages)
    light = [sensor(pressed(normal_force=0.3), k * DT) for k in range(200)]
    firm = [sensor(pressed(normal_force=3.0), (200 + k) * DT) for k in range(200)]
    assert np.mean([r.prob[0] > 0.5 for r in light]) < 0.02
    assert np.mean([r.prob[0] > 0.5 for r in firm[1:]]) > 0.97


@pytest.mark.parametrize("name", list(PRESETS))
def test_same_seed_same_outputs_different_seed_different(name: str) -> None:
    readings = random_readings(200)

    def outputs(seed: int, sensor: TactileSensor | None = None) -> np.ndarray:
        sensor = sensor or TactileSensor(name, RADIUS)
        sensor.reset(np.random.default_rng(seed))
        out = [sensor(r, k * DT) for k, r in enumerate(readings)]
        return np.concatenate(
            [np.concatenate([r.prob, r.point.ravel(), r.force.ravel()]) for r in out]
        )

    reused = TactileSensor(name, RADIUS)
    first = outputs(1, reused)
    np.testing.assert_array_equal(outputs(1), first)
    np.testing.assert_array_equal(outputs(1, reused), first)  # reset clears all state
    if name != "none":
        assert not np.array_equal(outputs(2), first)


def test_no_draws_from_the_global_numpy_generator() -> None:
    state = np.random.get_state()[1].copy()  # noqa: NPY002 (the legacy global generator)
    sensor = TactileSensor("harsh", RADIUS)
    sensor.reset(np.random.default_rng(0))
    for k, reading in enumerate(random_readings(100)):
        sensor(reading, k * DT)
    np.testing.assert_array_equal(np.random.get_state()[1], state)  # noqa: NPY002


@pytest.mark.parametrize("name", list(PRESETS))
def test_input_is_never_mutated_and_outputs_are_independent(name: str) -> None:
    sensor = TactileSensor(name, RADIUS)
    sensor.reset(np.random.default_rng(0))
    readings = random_readings(60)
    originals = [r.copy() for r in readings]
    previous = None
    for k, reading in enumerate(readings):
        out = sensor(reading, k * DT)
        assert_same(reading, originals[k])
        if previous is not None:  # scribbling on an output must not reach the sensor's state
            previous.point[:] = np.nan
            previous.force[:] = np.nan
        assert np.all(np.isfinite(out.point)) and np.all(np.isfinite(out.force))
        previous = out


@pytest.mark.parametrize("stage", [SampleHold(100.0), Latency(1, 200.0)])
def test_state_does_not_alias_the_callers_reading(stage: StageSpec) -> None:
    # A caller that reuses one reading object in place must not change held or delayed samples.
    sensor = sensor_of(stage)
    reading = pressed()
    sensor(reading, 0.0)
    reading.point[:] = np.nan
    reading.force[:] = np.nan
    out = sensor(reading, DT)
    np.testing.assert_array_equal(out.point, pressed().point)
    np.testing.assert_array_equal(out.force, pressed().force)


def test_specs_presets_and_running_sensors_pickle() -> None:
    for noise in PRESETS.values():
        assert pickle.loads(pickle.dumps(noise)) == noise
    sensor = TactileSensor("paper", RADIUS)
    sensor.reset(np.random.default_rng(5))
    readings = random_readings(40)
    for k, reading in enumerate(readings[:20]):
        sensor(reading, k * DT)
    clone = pickle.loads(pickle.dumps(sensor))
    for k, reading in enumerate(readings[20:], start=20):
        assert_same(clone(reading, k * DT), sensor(reading, k * DT))


def test_make_tactile_noise() -> None:
    assert make_tactile_noise("paper") is PRESETS["paper"]
    custom = TactileNoise([ForceNoise(0.1)])
    assert make_tactile_noise(custom) is custom
    assert custom.stages == (ForceNoise(0.1),)
    with pytest.raises(ValueError, match="none, paper, harsh"):
        make_tactile_noise("noisy")
    with pytest.raises(TypeError):
        make_tactile_noise(3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "make",
    [
        lambda: SampleHold(0.0),
        lambda: SampleHold(-100.0),
        lambda: SampleHold(math.nan),
        lambda: Latency(-1),
        lambda: Latency(1, rate_hz=0.0),
        lambda: MinForce(-0.1),
        lambda: LocationNoise(-0.01),
        lambda: ForceNoise(math.inf),
        lambda: ContactProbability(0.5, 0.0),
        lambda: ContactProbability(-0.5, 0.1),
        lambda: ContactProbability(0.5, 0.1, logit_std=-1.0),
        lambda: FalsePositive(1.5),
        lambda: FalsePositive(0.1, force_newton=-1.0),
        lambda: Dropout(-0.1),
        lambda: Dropout(math.nan),
        lambda: TactileNoise((SampleHold(100.0), Latency(1, 200.0))),
        lambda: TactileSensor("paper", 0.0),
    ],
)
def test_bad_parameters_raise_value_error(make: Callable[[], object]) -> None:
    with pytest.raises(ValueError):
        make()


@pytest.mark.parametrize(
    "make",
    [
        lambda: Latency(1.5),  # type: ignore[arg-type]
        lambda: Latency(True),
        lambda: SampleHold("200"),  # type: ignore[arg-type]
        lambda: ForceNoise(None),  # type: ignore[arg-type]
    ],
)
def test_non_numbers_raise_type_error(make: Callable[[], object]) -> None:
    with pytest.raises(TypeError, match="must be"):
        make()


def test_not_a_stage_and_not_reset() -> None:
    with pytest.raises(TypeError):
        TactileNoise((0.5,))  # type: ignore[arg-type]
    with pytest.raises(RuntimeError, match="reset"):
        TactileSensor("paper", RADIUS)(pressed(), 0.0)
