import numpy as np
import pytest

from agrnav.errors import BadArgumentError
from agrnav.sim.energy import EnergyConfig, EnergyModel, Mode, trip_energy


def test_paper_powers_are_the_defaults():
    cfg = EnergyConfig()
    assert (cfg.fly_w, cfg.hover_w, cfg.ground_w) == (987.61, 532.07, 197.52)


def test_scripted_trajectory_energy_matches_hand_computation():
    # 10 samples driving at 1 m/s, 4 samples hovering in place at 1 m, 6 samples flying at 2 m/s at 1 m.
    dt = 0.1
    ground = [(0.1 * k, 0.0, 0.0) for k in range(10)]
    hover = [(1.0, 0.0, 1.0)] * 4
    fly = [(1.0 + 0.2 * k, 0.0, 1.0) for k in range(6)]
    p = np.array(ground + hover + fly)
    v = np.zeros_like(p)
    v[:10, 0] = 1.0
    v[14:, 0] = 2.0
    e = EnergyModel().trajectory_energy(p, dt, velocities_mps=v)
    expected = 10 * 0.1 * 197.52 + 4 * 0.1 * 532.07 + 6 * 0.1 * 987.61
    assert e.energy_j == pytest.approx(expected, rel=1e-12)
    assert e.ground_time_s == pytest.approx(1.0)
    assert e.hover_time_s == pytest.approx(0.4)
    assert e.fly_time_s == pytest.approx(0.6)
    assert e.air_time_s == pytest.approx(1.0)
    assert e.duration_s == pytest.approx(2.0)
    assert e.average_power_w == pytest.approx(expected / 2.0)


def test_speed_from_finite_differences_when_no_velocity_given():
    # Straight flight at 1 m height, 0.5 m per 0.1 s = 5 m/s -> fly everywhere.
    p = np.array([(0.5 * k, 0.0, 1.0) for k in range(5)])
    e = EnergyModel().trajectory_energy(p, 0.1)
    assert e.fly_time_s == pytest.approx(0.5)
    assert e.energy_j == pytest.approx(5 * 0.1 * 987.61)


def test_mode_at_thresholds():
    m = EnergyModel(EnergyConfig(ground_z_m=0.1, hover_speed_mps=0.2))
    z = np.array([0.0, 0.0999999, 0.1, 0.1, 0.1, 3.0])
    s = np.array([5.0, 0.0, 0.0, 0.1999999, 0.2, 2.5])
    assert m.mode(z, s).tolist() == [Mode.GROUND, Mode.GROUND, Mode.HOVER, Mode.HOVER, Mode.FLY, Mode.FLY]
    assert int(m.mode(0.05, 0.0)) == Mode.GROUND
    assert int(m.mode(2.0, 0.0)) == Mode.HOVER


def test_empty_path_is_zero_joules_and_single_sample_is_one_step():
    m = EnergyModel()
    e = m.trajectory_energy(np.zeros((0, 3)), 0.05)
    assert e.energy_j == 0.0 and e.average_power_w == 0.0
    assert m.trajectory_energy(np.zeros((1, 3)), 0.5).energy_j == pytest.approx(0.5 * 197.52)


def test_step_energy_and_custom_powers():
    m = EnergyModel(EnergyConfig(fly_w=10.0, hover_w=5.0, ground_w=1.0))
    assert m.step_energy_j(1.0, 1.0, 2.0) == pytest.approx(20.0)
    assert m.step_energy_j(1.0, 0.0, 2.0) == pytest.approx(10.0)
    assert m.step_energy_j(0.0, 1.0, 2.0) == pytest.approx(2.0)


@pytest.mark.parametrize("kw", [{"fly_w": -1.0}, {"hover_w": 0.0}, {"ground_w": float("nan")},
                                {"ground_z_m": -0.1}, {"hover_speed_mps": float("inf")}])
def test_invalid_powers_raise_naming_the_field(kw):
    with pytest.raises(BadArgumentError, match=list(kw)[0]):
        EnergyConfig(**kw)


@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan")])
def test_bad_dt_raises(dt):
    with pytest.raises(BadArgumentError, match="dt_s"):
        EnergyModel().trajectory_energy(np.zeros((3, 3)), dt)
    with pytest.raises(BadArgumentError, match="dt_s"):
        EnergyModel().step_energy_j(0.0, 0.0, dt)


def test_bad_shapes_raise():
    with pytest.raises(BadArgumentError, match="positions_m"):
        EnergyModel().trajectory_energy(np.zeros((3, 2)), 0.1)
    with pytest.raises(BadArgumentError, match="velocities_mps"):
        EnergyModel().trajectory_energy(np.zeros((3, 3)), 0.1, velocities_mps=np.zeros((2, 3)))


def test_default_model_is_the_papers_table_2_and_the_parents_mode_rule():
    """The defaults themselves (not passed explicitly): Table 2's powers, ground below 0.1 m, hover
    below 0.2 m/s horizontally; doubling either threshold or a power must fail here."""


    m = EnergyModel()
    assert [float(m.power_w(k)) for k in (Mode.GROUND, Mode.HOVER, Mode.FLY)] == [197.52, 532.07, 987.61]
    z = np.array([0.0, 0.099, 0.1, 0.15, 0.19, 1.0, 1.0, 1.0])
    s = np.array([2.0, 2.0, 2.0, 0.0, 0.0, 0.19, 0.21, 2.5])
    assert m.mode(z, s).tolist() == [Mode.GROUND, Mode.GROUND, Mode.FLY, Mode.HOVER, Mode.HOVER,
                                     Mode.HOVER, Mode.FLY, Mode.FLY]
    with pytest.raises(BadArgumentError, match="NaN"):
        m.mode(np.array([np.nan]), np.array([0.0]))


def test_average_power_of_a_short_trajectory_and_empty_breakdown():
    # 0.5 s of flight: the average power is the flight power (not 0 because the trip is under a second).
    p = np.array([(0.5 * k, 0.0, 1.0) for k in range(5)])
    e = EnergyModel().trajectory_energy(p, 0.1)
    assert e.duration_s == pytest.approx(0.5) and e.average_power_w == pytest.approx(987.61)
    empty = EnergyModel().trajectory_energy(np.zeros((0, 3)), 0.1)
    assert (empty.energy_j, empty.duration_s, empty.ground_time_s, empty.hover_time_s, empty.fly_time_s) == \
        (0.0, 0.0, 0.0, 0.0, 0.0)


def test_horizontal_speed_uses_x_and_y_of_the_given_velocities_not_z():
    m = EnergyModel()
    p = np.array([(0.0, 0.0, 1.0)] * 3)
    # sideways at 0.5 m/s: flight; straight up at 1 m/s: hover (a vertical climb has no separate power)
    v = np.array([(0.0, 0.5, 0.0), (0.0, 0.0, 1.0), (0.0, 0.5, 0.0)])
    e = m.trajectory_energy(p, 0.1, velocities_mps=v)
    assert e.fly_time_s == pytest.approx(0.2) and e.hover_time_s == pytest.approx(0.1)
    # finite differences likewise use x and y only: a sideways drift flies, a climb hovers
    side = np.array([(0.0, 0.1 * k, 1.0) for k in range(4)])
    up = np.array([(0.0, 0.0, 1.0 + 0.1 * k) for k in range(4)])
    assert m.trajectory_energy(side, 0.1).fly_time_s == pytest.approx(0.4)
    assert m.trajectory_energy(up, 0.1).hover_time_s == pytest.approx(0.4)


@pytest.mark.parametrize("mode", [3, -1, [0, 1, 2, 3], [-1, 0]])
def test_power_of_a_mode_outside_0_to_2_is_refused(mode):
    with pytest.raises(BadArgumentError, match="modes in 0..2"):
        EnergyModel().power_w(np.asarray(mode))


def test_power_of_each_mode_and_an_empty_array():
    m = EnergyModel()
    assert m.power_w(np.array([2, 0, 1])).tolist() == [987.61, 197.52, 532.07]
    assert m.power_w(np.zeros(0, dtype=np.uint8)).shape == (0,)


def test_trip_energy_by_hand():
    """Uneven samples; each segment is metered by its midpoint's height and its own x-y speed."""
    t = np.array([0.0, 1.0, 1.5, 3.5, 4.0, 5.0])
    p = np.array([(0.0, 0.0, 0.0),    # drive 1.5 m in 1 s: ground
                  (1.5, 0.0, 0.0),    # climb 0.4 m in 0.5 s, midpoint 0.2 m, no x-y motion: hover
                  (1.5, 0.0, 0.4),    # 3 m along y in 2 s at 0.4 m: fly
                  (1.5, 3.0, 0.4),    # descend to 0.15 m in 0.5 s, midpoint 0.275 m: hover
                  (1.5, 3.0, 0.15),   # 0.1 m in 1 s while landing: starts airborne, midpoint 0.075 m: ground
                  (1.6, 3.0, 0.0)])
    e = trip_energy(t, p)
    energy = 197.52 * 1.0 + 532.07 * 0.5 + 987.61 * 2.0 + 532.07 * 0.5 + 197.52 * 1.0
    assert e["energy_j"] == pytest.approx(energy, rel=1e-12)
    assert e["time_s"] == 5.0
    assert e["air_time_s"] == pytest.approx(3.0)
    assert e["length_m"] == pytest.approx(1.5 + 0.4 + 3.0 + 0.25 + np.hypot(0.1, 0.15), rel=1e-12)
    assert e["avg_power_w"] == pytest.approx(energy / 5.0, rel=1e-12)
    # the model passed in is the one used
    cheap = trip_energy(t, p, EnergyModel(EnergyConfig(fly_w=10.0, hover_w=5.0, ground_w=1.0)))
    assert cheap["energy_j"] == pytest.approx(1.0 + 2.5 + 20.0 + 2.5 + 1.0)


def test_trip_energy_of_too_few_samples_or_no_time():
    zero = {"energy_j": 0.0, "time_s": 0.0, "air_time_s": 0.0, "length_m": 0.0, "avg_power_w": 0.0}
    assert trip_energy(np.zeros(1), np.zeros((1, 3))) == zero
    assert trip_energy(np.zeros(0), np.zeros((0, 3))) == zero
    # two samples at one time: nothing spent, no average power (not a division by zero)
    e = trip_energy(np.array([2.0, 2.0]), np.array([(0.0, 0.0, 1.0), (0.0, 0.0, 1.0)]))
    assert e["energy_j"] == 0.0 and e["time_s"] == 0.0 and e["avg_power_w"] == 0.0


@pytest.mark.parametrize("z,s", [(np.nan, 0.0), (1.0, np.nan), (np.inf, 0.0), (1.0, -np.inf)])
def test_nonfinite_height_or_speed_is_refused(z, s):
    with pytest.raises(BadArgumentError, match="NaN or Inf"):
        EnergyModel().mode(np.array([0.5, z]), np.array([0.0, s]))
    with pytest.raises(BadArgumentError, match="NaN or Inf"):
        EnergyModel().step_energy_j(z, s, 0.1)


def test_trip_energy_average_power_of_a_trip_under_a_second():
    t = np.array([0.0, 0.25, 0.5])
    p = np.array([(0.0, 0.0, 1.0), (1.0, 0.0, 1.0), (2.0, 0.0, 1.0)])  # 4 m/s at 1 m: flight
    e = trip_energy(t, p)
    assert e["time_s"] == 0.5 and e["avg_power_w"] == pytest.approx(987.61, rel=1e-12)
