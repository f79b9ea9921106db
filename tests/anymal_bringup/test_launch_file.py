"""launch/slip_test.launch.py starts the same graph as the PyPI launcher (launcher.NODES).

launch and launch_ros are not installable here: the file is read with `ast` and its
generate_launch_description() is run against stand-ins that record what it builds.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
import types
from pathlib import Path

import yaml

from anymal_bringup.launcher import NODES, config_path, node_command

LAUNCH_FILE = Path(__file__).resolve().parents[2] / "src/anymal_bringup/launch/slip_test.launch.py"


class _Recorded:
    def __init__(self, *args: object, **kwargs: object) -> None:
        self.args, self.kwargs = args, kwargs


def _stub_launch(monkeypatch) -> None:
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument"],
        "launch.conditions": ["IfCondition"],
        "launch.substitutions": ["LaunchConfiguration"],
        "launch_ros": [],
        "launch_ros.actions": ["Node"],
        "launch_ros.parameter_descriptions": ["ParameterValue"],
    }
    for module, classes in names.items():
        stub = types.ModuleType(module)
        for cls in classes:
            setattr(stub, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, stub)


def _load():
    spec = importlib.util.spec_from_file_location("slip_test_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_file_imports_launch_lazily_and_takes_nodes_from_the_launcher():
    tree = ast.parse(LAUNCH_FILE.read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert [(n.module, [a.name for a in n.names]) for n in top] == [
        ("anymal_bringup.launcher", ["node_descriptions", "state_publisher_description"])
    ]
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)}
    executables = {exe for _name, exe, _cfg in NODES.values()}
    assert not strings & executables, "executables must come from launcher.NODES"


def test_launch_file_builds_the_launchers_nodes_with_its_yaml_files(monkeypatch):
    _stub_launch(monkeypatch)
    module = _load()
    description = module.generate_launch_description()
    (actions,) = description.args
    nodes = [a.kwargs for a in actions if type(a).__name__ == "Node"]
    declared = [a.args[0] for a in actions if type(a).__name__ == "DeclareLaunchArgument"]
    assert declared == [*module.ARGUMENTS, "state_publisher"]
    *graph, viewer = nodes
    assert [n["package"] for n in graph] == list(NODES)
    # the state publisher (RViz/Foxglove), optional, with anymal_sim's YAML for it
    assert (viewer["package"], viewer["executable"]) == ("anymal_sim", "anymal_state_publisher")
    assert Path(viewer["parameters"][0]).name == "anymal_state_publisher.yaml"
    assert Path(viewer["parameters"][0]).is_file()
    assert type(viewer["condition"]).__name__ == "IfCondition"
    for n in graph:
        name, exe, _cfg = NODES[n["package"]]
        assert (n["name"], n["executable"], n["output"]) == (name, exe, "screen")
        assert n["parameters"][0] == str(config_path(n["package"]))
        argv = node_command(n["package"])  # what the PyPI launcher runs
        assert Path(argv[0]).name == exe or argv[1:3] == ["-m", f"{n['package']}.node"]
        assert argv[argv.index("--params-file") + 1] == n["parameters"][0]
    by_pkg = {n["package"]: n["parameters"] for n in graph}
    for arg, (package, param, _default, _text) in module.ARGUMENTS.items():
        assert param in by_pkg[package][1], (arg, by_pkg[package])
        value = by_pkg[package][1][param]
        if arg in module.STRING_ARGUMENTS:  # FI "1.0" must reach the node as a string
            assert type(value).__name__ == "ParameterValue" and value.kwargs["value_type"] is str


def test_launch_arguments_set_parameters_the_node_yaml_declares():
    module = _load()
    for arg, (package, param, default, _text) in module.ARGUMENTS.items():
        name = NODES[package][0]
        params = yaml.safe_load(config_path(package).read_text())[f"/**/{name}"]["ros__parameters"]
        assert param in params, (arg, package, param)
        assert isinstance(default, str)  # launch argument defaults are strings


def test_sim2sim_without_the_training_package_is_refused_in_one_line(monkeypatch, capsys):
    import anymal_bringup.slip_run as st

    real = importlib.util.find_spec
    monkeypatch.setattr(
        st.importlib.util, "find_spec", lambda name, *a: None if name == "training" else real(name)
    )
    argv = ["--sim2sim", "--duration", "0.1", "--startup-timeout", "1", "--out", "/nonexistent/x"]
    assert st.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == st.SIM2SIM_NEEDS_TRAINING and "\n" not in err
