"""Plug-ins (agrnav.plugins): files and modules that register worlds, methods and models, loaded once and
again without complaint, broken ones named with their cause, and entry points loaded lazily once."""

from __future__ import annotations

import math
import sys
import textwrap
from dataclasses import dataclass
from importlib.metadata import EntryPoint
from types import SimpleNamespace

import pytest

from agrnav import plugins
from agrnav.bench.navigation import BenchConfig, validate
from agrnav.errors import BadArgumentError, BadConfigError
from agrnav.plugins import load_plugin, load_plugins, normalize_plugin, plugin_module_name
from agrnav.sim import methods
from agrnav.world import layout

#: A 10 x 10 m room with one box, start and goal 6 m apart on a random line; no start_yaw_rad given.
ROOM = textwrap.dedent('''
    from agrnav.world.generators import perimeter, register_world
    from agrnav.world.primitives import CLS_CAR, CLS_ROAD, Box, GroundPatch

    LOADS = globals().get("LOADS", 0) + 1

    @register_world({name!r})
    def tiny_room(rng):
        y = float(rng.uniform(-2.0, 2.0))
        prims = [GroundPatch((-5, -5), (5, 5), CLS_ROAD), *perimeter((-5, -5), (5, 5), 0.2, 3.0),
                 Box((-0.5, y + 1.5, 0.0), (0.5, y + 2.5, 1.0), CLS_CAR)]
        return {{"bounds_min_m": (-5, -5, 0), "bounds_max_m": (5, 5, 3), "primitives": tuple(prims),
                "start_m": (-3.0, y, 0.0), "goal_m": (3.0, y + 1.0, 0.0)}}
''')


@pytest.fixture
def registered():
    """Names to drop from the registries (and modules from sys.modules) after the test."""
    names = SimpleNamespace(worlds=[], methods=[], models=[], modules=[])
    yield names
    for n in names.worlds:
        layout._REGISTRY.pop(n, None)
    for n in names.methods:
        methods._REGISTRY.pop(n, None)
        methods._TAKES_DTYPE.pop(n, None)
    if names.models:
        from agrnav.perception import registry

        for n in names.models:
            registry._MODELS.pop(n, None)
    for m in names.modules:
        sys.modules.pop(m, None)


def _room_file(tmp_path, registered, name, file="room_plugin.py"):
    path = tmp_path / file
    path.write_text(ROOM.format(name=name))
    registered.worlds.append(name)
    registered.modules.append(plugin_module_name(path))
    return path


def test_a_file_plugin_registers_its_world_and_loading_it_again_is_quiet(tmp_path, registered):
    path = _room_file(tmp_path, registered, "plugin_room_a")
    assert "plugin_room_a" not in layout.world_names()
    module = load_plugin(str(path))
    assert module.__name__ == plugin_module_name(path) and sys.modules[module.__name__] is module
    assert "plugin_room_a" in layout.world_names()
    w = layout.make_world("plugin_room_a", 4)
    # no start_yaw_rad in the layout: the robot starts facing the goal
    assert math.isclose(w.start_yaw_rad, math.atan2(w.goal_m[1] - w.start_m[1], w.goal_m[0] - w.start_m[0]))
    assert w.start_yaw_rad > 0.1
    # loaded again in this process: the module is not run a second time
    assert load_plugin(str(path)) is module and module.LOADS == 1
    # as a worker process does: the file run afresh under the same module name registers quietly
    first = layout._REGISTRY["plugin_room_a"]
    del sys.modules[module.__name__]
    again = load_plugin(str(path))
    assert again is not module and layout._REGISTRY["plugin_room_a"] is not first
    assert layout.make_world("plugin_room_a", 4) == w
    # another file registering the same name is a clash naming both functions' modules
    other = _room_file(tmp_path, registered, "plugin_room_a", file="other_plugin.py")
    with pytest.raises(BadArgumentError, match=r"world 'plugin_room_a': already registered by agrnav_plugin_room"):
        load_plugin(str(other))


def test_the_module_name_of_a_file_depends_on_its_resolved_path_only(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    p = tmp_path / "sub" / "my-plugin.py"
    monkeypatch.chdir(tmp_path)
    same = plugin_module_name(p)
    assert plugin_module_name("sub/my-plugin.py") == same == plugin_module_name("./sub/../sub/my-plugin.py")
    assert plugin_module_name(p).startswith("agrnav_plugin_my_plugin_")
    assert plugin_module_name(p) != plugin_module_name(tmp_path / "my-plugin.py")
    assert normalize_plugin("sub/my-plugin.py") == str(p.resolve())
    assert normalize_plugin("pkg.worlds") == "pkg.worlds"


def test_a_dotted_module_plugin_is_imported_from_sys_path(tmp_path, monkeypatch, registered):
    pkg = tmp_path / "plugpkg_for_test"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "worlds.py").write_text(ROOM.format(name="plugin_room_dotted"))
    monkeypatch.syspath_prepend(str(tmp_path))
    registered.worlds.append("plugin_room_dotted")
    registered.modules += ["plugpkg_for_test", "plugpkg_for_test.worlds"]
    cfg = validate(BenchConfig(envs=("plugin_room_dotted",), methods=("zhang",), plugins=("plugpkg_for_test.worlds",)))
    assert cfg.plugins == ("plugpkg_for_test.worlds",)
    assert sys.modules["plugpkg_for_test.worlds"].LOADS == 1
    assert load_plugins(["plugpkg_for_test.worlds"]) == ("plugpkg_for_test.worlds",)
    assert sys.modules["plugpkg_for_test.worlds"].LOADS == 1
    assert layout.make_world("plugin_room_dotted", 0).name == "plugin_room_dotted"


@pytest.mark.parametrize("content, spec, match", [
    (None, "missing_plugin.py", r"plugin '.*missing_plugin\.py': expected an existing \.py file, found no file"),
    ("x = (\n", "syntax_plugin.py", r"plugin '.*syntax_plugin\.py': .*found SyntaxError: .*syntax_plugin\.py:1"),
    ("import math\nraise RuntimeError('no licence server')\n", "raising_plugin.py",
     r"plugin '.*raising_plugin\.py': .*found RuntimeError: no licence server \(at .*raising_plugin\.py:2\)"),
    ("import no_such_dependency_for_test\n", "importing_plugin.py",
     r"plugin '.*importing_plugin\.py': .*ModuleNotFoundError: No module named 'no_such_dependency_for_test'"),
    ("", "plugin.txt", r"plugin '.*plugin\.txt': expected a \.py file, found a \.txt path"),
    (None, "no_such_module_for_test.worlds",
     r"plugin 'no_such_module_for_test.worlds': expected an importable module, found no module named "
     r"'no_such_module_for_test'"),
    (None, "not a module", r"plugin 'not a module': expected a path to a \.py file or a dotted module name"),
])
def test_a_plugin_that_cannot_be_loaded_is_named_with_its_cause(tmp_path, monkeypatch, content, spec, match):
    monkeypatch.chdir(tmp_path)
    if content is not None:
        (tmp_path / spec).write_text(content)
    with pytest.raises(BadArgumentError, match=match):
        load_plugin(spec)
    if spec.endswith(".py"):  # nothing half-imported is left behind: a fixed file loads next time
        assert plugin_module_name(tmp_path / spec) not in sys.modules


# ----- entry points ----------------------------------------------------------------------------------
@dataclass
class FakeEntryPoint:
    """What importlib.metadata gives (name, value, group, dist, load), for modules on a tmp sys.path."""

    name: str
    value: str
    group: str
    dist_name: str = "fake-dist"

    @property
    def dist(self):
        return SimpleNamespace(name=self.dist_name)

    def load(self):
        return EntryPoint(self.name, self.value, self.group).load()


@pytest.fixture
def fake_entry_points(tmp_path, monkeypatch):
    """Entry points served from a dict {group: [FakeEntryPoint]}, counting the lookups per group."""
    table: dict[str, list] = {}
    calls: dict[str, int] = {}

    def entry_points(group):
        calls[group] = calls.get(group, 0) + 1
        return table.get(group, [])

    monkeypatch.setattr(plugins, "_entry_points", entry_points)
    monkeypatch.setattr(plugins, "_loaded_groups", set())
    monkeypatch.syspath_prepend(str(tmp_path))
    return table, calls


def test_entry_points_register_worlds_methods_and_models_once_when_first_used(tmp_path, fake_entry_points,
                                                                           registered):
    table, calls = fake_entry_points
    (tmp_path / "ep_worlds_for_test.py").write_text(ROOM.format(name="ep_room_module") + textwrap.dedent('''
        def second_room(rng):
            return tiny_room(rng)
    '''))
    (tmp_path / "ep_methods_for_test.py").write_text(textwrap.dedent('''
        from agrnav.planning.fan import FanPlanner
        from agrnav.sim.methods import Method

        def straight(checkpoints_dir=None, predictor=None, planner_config=None):
            return Method("ep_method", planner=FanPlanner())

        def tiny_net(**kwargs):
            import torch
            return torch.nn.Identity()
    '''))
    table["agrnav.worlds"] = [FakeEntryPoint("ep_room_module", "ep_worlds_for_test", "agrnav.worlds"),
                              FakeEntryPoint("ep_room_func", "ep_worlds_for_test:second_room", "agrnav.worlds")]
    table["agrnav.methods"] = [FakeEntryPoint("ep_method", "ep_methods_for_test:straight", "agrnav.methods")]
    table["agrnav.models"] = [FakeEntryPoint("ep_net", "ep_methods_for_test:tiny_net", "agrnav.models")]
    registered.worlds += ["ep_room_module", "ep_room_func"]
    registered.methods.append("ep_method")
    registered.models.append("ep_net")
    registered.modules += ["ep_worlds_for_test", "ep_methods_for_test"]

    assert calls == {}  # nothing is looked up before a registry is used
    names = layout.world_names()
    assert {"ep_room_module", "ep_room_func", "square_room"} <= set(names)
    assert calls == {"agrnav.worlds": 1}
    assert layout.make_world("ep_room_func", 2).primitives == layout.make_world("ep_room_module", 2).primitives
    assert calls == {"agrnav.worlds": 1}  # once per process
    assert "ep_method" in methods.method_names()
    assert type(methods.make_method("ep_method").planner).__name__ == "FanPlanner"
    assert calls == {"agrnav.worlds": 1, "agrnav.methods": 1}
    from agrnav.perception.registry import build_model, model_names

    assert "ep_net" in model_names() and type(build_model("ep_net")).__name__ == "Identity"
    assert calls == {"agrnav.worlds": 1, "agrnav.methods": 1, "agrnav.models": 1}


def test_a_failing_entry_point_names_the_entry_point_and_its_distribution(fake_entry_points):
    table, calls = fake_entry_points
    table["agrnav.worlds"] = [FakeEntryPoint("broken_world", "no_such_module_for_test:make", "agrnav.worlds",
                                             dist_name="acme-worlds")]
    for _ in range(2):  # raised at every use until fixed, not swallowed after the first
        with pytest.raises(BadConfigError, match=r"entry point 'broken_world' = 'no_such_module_for_test:make' "
                                                 r"\(group 'agrnav.worlds'\) of acme-worlds: expected it to import, "
                                                 r"found ModuleNotFoundError"):
            layout.world_names()
    assert calls == {"agrnav.worlds": 2}
    table["agrnav.worlds"] = [FakeEntryPoint("not_callable", "math:pi", "agrnav.worlds", dist_name="acme-worlds")]
    with pytest.raises(BadConfigError, match=r"'not_callable'.*of acme-worlds: expected a module or a callable.*float"):
        layout.make_world("square_room", 0)
    table["agrnav.worlds"] = []
    assert "square_room" in layout.world_names()


def test_the_real_lookup_returns_each_entry_point_once(monkeypatch):
    ep = EntryPoint("dup", "pkg.mod:fn", "agrnav.worlds")
    monkeypatch.setattr(plugins.importlib.metadata, "entry_points", lambda group: [ep, ep] if group == "g" else [])
    assert plugins._entry_points("g") == [ep]
    with pytest.raises(BadArgumentError, match=r"load_entry_points.kind: expected one of .*found 'planners'"):
        plugins.load_entry_points("planners", lambda name, fn: None)


def test_a_ray_task_loads_the_runs_plugins_before_its_trial(tmp_path, registered):
    from agrnav.bench.ray_backend import _call  # the task body; ray itself is not needed to run it

    path = _room_file(tmp_path, registered, "plugin_room_ray")
    assert "plugin_room_ray" not in layout.world_names()
    names = _call(lambda spec: layout.world_names(), None, (str(path),))
    assert "plugin_room_ray" in names
