"""The command line's layout: one module per command, named after it, registered in
cli/main.py, importing nothing heavy at top level."""

import ast
from pathlib import Path

from spatial_pendulum.cli.main import COMMANDS, build_parser

CLI = Path(__file__).resolve().parent.parent / "src" / "spatial_pendulum" / "cli"
#: The commands of the README's usage section (a module's name is its command's with
#: "-" written "_": cli/chaos_map.py is "chaos-map").
EXPECTED = {"simulate", "plot", "paper", "equations", "validate", "exact", "accuracy",
            "animate", "explore", "lyapunov", "poincare", "divergence", "chaos-map",
            "control", "identify", "sweep", "orbits"}


def _module(command: str) -> str:
    return command.replace("-", "_")


def _subcommands() -> set[str]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    return set(sub.choices)


def test_one_module_per_command_named_after_it():
    modules = {f.stem for f in CLI.glob("*.py") if not f.stem.startswith("_")} - {"main"}
    assert modules == {_module(c) for c in EXPECTED}
    assert {c.rsplit(".", 1)[1] for c in COMMANDS} == {_module(c) for c in EXPECTED}
    assert len(COMMANDS) == len(EXPECTED)
    assert _subcommands() == EXPECTED


def test_command_modules_import_only_the_standard_library_at_top_level():
    for name in EXPECTED:
        tree = ast.parse((CLI / f"{_module(name)}.py").read_text())
        top = set()
        for node in tree.body:
            if isinstance(node, ast.Import):
                top.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                top.add((node.module or "").split(".")[0])
        assert top <= {"__future__", "argparse", "json", "math", "pathlib", "typing"}, name


def test_every_option_has_help_text():
    """Every option and argument of every command explains itself in --help."""
    import argparse

    from spatial_pendulum.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for name, p in sub.choices.items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if not action.help:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert missing == []
