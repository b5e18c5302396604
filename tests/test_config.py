from dataclasses import dataclass, field

import pytest

from agrnav import config
from agrnav.errors import BadConfigError


@dataclass(frozen=True)
class Inner:
    max_vel_mps: float = field(default=2.5, metadata={"help": "speed limit"})
    shape: tuple[int, int, int] = (64, 64, 16)


@dataclass(frozen=True)
class Outer:
    name: str = "x"
    inner: Inner = Inner()
    weights: dict[str, float] = field(default_factory=dict)
    mode: str | None = None
    flag: bool = False


def test_yaml_round_trip(tmp_path):
    cfg = Outer(name="room", inner=Inner(1.5, (8, 8, 4)), weights={"road": 1.0}, mode="a", flag=True)
    path = config.save_yaml(cfg, tmp_path / "c.yaml")
    assert config.load_yaml(Outer, path) == cfg


def test_unknown_key_is_named(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: a\ninner:\n  max_vel_mps: 1.0\n  max_speed: 3\n")
    with pytest.raises(BadConfigError, match=r"max_speed") as e:
        config.load_yaml(Outer, p)
    assert str(p) in str(e.value)


@pytest.mark.parametrize("data,word", [
    ({"flag": "yes"}, "flag"),
    ({"inner": {"max_vel_mps": "fast"}}, "max_vel_mps"),
    ({"inner": {"shape": [1, 2]}}, "shape"),
    ({"name": 3}, "name"),
])
def test_wrong_types_are_named(data, word):
    with pytest.raises(BadConfigError, match=word):
        config.from_dict(Outer, data)


def test_int_accepted_for_float_and_missing_file(tmp_path):
    assert config.from_dict(Inner, {"max_vel_mps": 2}).max_vel_mps == 2.0
    with pytest.raises(BadConfigError, match="not found"):
        config.load_yaml(Outer, tmp_path / "nope.yaml")


def test_presets_by_name():
    @dataclass(frozen=True)
    class P:
        n: int = 1

    config.register_preset(P, "tiny")(lambda: P(2))
    assert config.preset(P, "tiny") == P(2)
    with pytest.raises(BadConfigError, match="tiny"):
        config.preset(P, "huge")
    assert config.field_help(Inner)["max_vel_mps"] == "speed limit"
    assert config.replace(P(), n=5) == P(5)


def test_a_literal_name_that_yaml_reads_as_a_boolean_stays_a_name(tmp_path):
    """`amp: off` (YAML 1.1: False) in a file and `--override amp=off` both mean the name 'off'."""
    from agrnav.training.train_config import TrainConfig

    p = tmp_path / "t.yaml"
    p.write_text("amp: off\n")
    assert config.load_yaml(TrainConfig, p).amp == "off"
    import typing

    assert config.parse_field_text("off", typing.get_type_hints(TrainConfig)["amp"], "amp") == "off"
    p.write_text("amp: yes\n")  # no name spelt like True: still refused, naming the field
    with pytest.raises(BadConfigError, match="amp"):
        config.load_yaml(TrainConfig, p)


def test_true_where_a_number_belongs_is_named_not_read_as_1():
    """`is_real` is the one number test of the checks: a bool is refused where an int or float is accepted."""
    from agrnav.errors import BadArgumentError, BadConfigError, is_real
    from agrnav.grid import GridSpec
    from agrnav.planning.planner import PlannerConfig, limits_bad
    from agrnav.sim.energy import EnergyConfig
    from agrnav.sim.episode import EpisodeConfig
    from agrnav.world.camera import CameraConfig

    assert is_real(1) and is_real(0.5) and not is_real(True) and not is_real(False) and not is_real("1")
    with pytest.raises(BadArgumentError, match="EpisodeConfig.dt_s.*True"):
        EpisodeConfig(dt_s=True)
    with pytest.raises(BadArgumentError, match="EnergyConfig.fly_w.*True"):
        EnergyConfig(fly_w=True)
    with pytest.raises(BadConfigError, match="CameraConfig.fx_px.*True"):
        CameraConfig(fx_px=True)
    with pytest.raises(BadArgumentError, match="voxel_m.*True"):
        GridSpec.from_bounds((0, 0, 0), (1, 1, 1), True)
    assert "knot_span_s" in limits_bad(PlannerConfig(knot_span_s=True))
    # the numbers themselves still pass
    EpisodeConfig(dt_s=0.05)
    assert limits_bad(PlannerConfig()) is None


def test_every_vehicle_speed_limit_is_the_papers():
    # One home (agrnav.paper.MAX_SPEED_MPS): the simulated robot, the three planners' per-axis velocity limits and
    # the nominal ground speed all read it; a config that kept its own 2.5 would drift when the number changes.
    from agrnav.paper import MAX_SPEED_MPS
    from agrnav.planning.fan import FanConfig
    from agrnav.planning.kinodynamic import SearchConfig
    from agrnav.planning.optimizer import OptimizerConfig
    from agrnav.planning.speed_compensation import SpeedCompensationConfig
    from agrnav.sim.robot import RobotConfig

    found = {"RobotConfig.max_speed_mps": RobotConfig().max_speed_mps,
             "SearchConfig.max_vel_mps": SearchConfig().max_vel_mps,
             "OptimizerConfig.max_vel_mps": OptimizerConfig().max_vel_mps,
             "FanConfig.max_vel_mps": FanConfig().max_vel_mps,
             "SpeedCompensationConfig.nominal_mps": SpeedCompensationConfig().nominal_mps}
    assert found == dict.fromkeys(found, MAX_SPEED_MPS)
    assert MAX_SPEED_MPS == 2.5  # section V of the paper
