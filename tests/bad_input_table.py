"""Write docs/BAD_INPUT.md from the records of tests/test_bad_input.py.

    python tests/bad_input_table.py --write docs/BAD_INPUT.md   # regenerate
    python tests/bad_input_table.py                             # print it
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).parent


def _records() -> tuple:
    spec = importlib.util.spec_from_file_location("_bad_input_records", HERE / "test_bad_input.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module.BAD_INPUTS


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def render() -> str:
    """The document: one row per record, in the records' order."""
    lines = [
        "# Bad inputs and what they get",
        "",
        "Every bad input below is refused with an error of `elasticjoint.errors` (or the exception named)",
        "whose message names the value, before any simulation work where it can be; the test named checks",
        "the error's class and the message excerpt. An input that is legal but could do harm (a name that",
        "looks like HTML) is \"accepted\": the row says what keeps it harmless, and the test checks that.",
        "",
        "Generated from `BAD_INPUTS` in `tests/test_bad_input.py` by",
        "`python tests/bad_input_table.py --write docs/BAD_INPUT.md`; do not edit by hand.",
        "",
        "| Input | What it gets | Test |",
        "| --- | --- | --- |",
    ]
    for r in _records():
        lines.append(f"| {_cell(r.name)} | {_cell(r.what_it_gets)} | `{_cell(r.test_id)}` |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, metavar="PATH", help="write the document there")
    args = parser.parse_args(argv)
    text = render()
    if args.write is None:
        sys.stdout.write(text)
    else:
        args.write.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
