"""The command line shared by the generators of committed source files
(``symbolic/codegen.py``, ``integrate/dop853_codegen.py``, ``benchmarks/gen_c.py``):
write the file, or with ``--check`` only compare and exit 1 if it is stale."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path


def generator_main(target: Path, generate: Callable[[str], str], rerun: str,
                   description: str, argv: list[str] | None = None) -> int:
    """``generate(current_text) -> new_text``; ``rerun`` is the command to print."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--check", action="store_true", help="only compare, exit 1 if stale")
    args = parser.parse_args(argv)
    current = target.read_text() if target.exists() else ""
    text = generate(current)
    if args.check:
        if current != text:
            print(f"{target} is stale: rerun {rerun}")
            return 1
        return 0
    if current == text:
        print(f"{target} is up to date")
    else:
        target.write_text(text)
        print(f"wrote {target}")
    return 0
