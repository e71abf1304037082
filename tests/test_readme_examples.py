"""Every Python example of README.md and docs/*.md runs, and prints the numbers shown below it.

An example is a fenced ``python`` block; its expected output is the next fenced block if that is
a ``text`` block (prose may stand between them, and a ``<!-- rtol X -->`` line for results that
are chaotic, such as a random packing's pressure). Every number of the expected output must match the printed one to
half a unit of its last written digit, or to ``rtol`` where one is given, so the README's own text
is the assertion: update the shown output and the test follows. The examples of one document run
in order in one fresh process, each from its own file (numba can cache what they compile), in a
temporary working directory.
"""

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```\n", re.MULTILINE | re.DOTALL)
RTOL = re.compile(r"<!--\s*rtol\s+([0-9.eE+-]+)\s*-->")
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")

RUNNER = textwrap.dedent("""
    import contextlib, io, json, runpy, sys
    outputs = []
    for path in sys.argv[1:]:
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            runpy.run_path(path, run_name="__main__")
        outputs.append(buffer.getvalue())
    print(json.dumps(outputs))
""")


def examples(text):
    """[(code, expected output or None, rtol)] of a Markdown text, in order."""
    blocks = list(BLOCK.finditer(text))
    found = []
    for k, block in enumerate(blocks):
        if block.group(1) != "python":
            continue
        following = blocks[k + 1] if k + 1 < len(blocks) else None
        between = text[block.end():following.start()] if following else ""
        is_output = following is not None and following.group(1) == "text"
        rtol = RTOL.search(between) if is_output else None
        found.append((block.group(2), following.group(2) if is_output else None,
                      float(rtol.group(1)) if rtol else 0.0))
    return found


def half_unit(token):
    """Half a unit of the last written digit of a number token ("24.05" -> 0.005, "6.303e+05" -> 50)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def mismatches(expected, printed, rtol):
    """Why ``printed`` does not show the numbers of ``expected``; [] if it does."""
    want, got = NUMBER.findall(expected), NUMBER.findall(printed)
    if len(want) != len(got):
        return [f"expected {len(want)} numbers, printed {len(got)}:\n{printed}"]
    return [f"{g} printed where {w} is shown" for w, g in zip(want, got)
            if abs(float(g) - float(w)) > half_unit(w) * (1 + 1e-9) + rtol * abs(float(w))]


def test_the_output_comparison_is_to_the_shown_digits():
    assert half_unit("24.05") == pytest.approx(0.005) and half_unit("6.303e+05") == pytest.approx(50.0)
    assert half_unit("633") == 0.5 and half_unit("45.1%"[:-1]) == pytest.approx(0.05)
    assert not mismatches("F = 24.05 N", "F = 24.0531 N", 0.0)
    assert mismatches("F = 24.05 N", "F = 24.0561 N", 0.0)
    assert not mismatches("P = 200 MPa", "P = 204 MPa", 0.03) and mismatches("P = 200 MPa", "P = 207 MPa", 0.03)
    assert mismatches("[1 2]", "[1 2 3]", 0.0)


def test_the_reader_pairs_each_example_with_its_output():
    text = ("```python\nprint(1)\n```\n\nProse between.\n\n<!-- rtol 0.02 -->\n```text\n1\n```\n"
            "```python\nx = 2\n```\n```bash\nls\n```\n```text\n2\n```\n")
    assert examples(text) == [("print(1)\n", "1\n", 0.02), ("x = 2\n", None, 0.0)]


@pytest.mark.parametrize("document", [d for d in DOCUMENTS if examples(d.read_text(encoding="utf-8"))],
                         ids=lambda d: str(d.relative_to(ROOT)))
def test_examples_run_and_print_what_the_document_shows(document, tmp_path):
    found = examples(document.read_text(encoding="utf-8"))
    missing = [code.splitlines()[0] for code, expected, _ in found if expected is None]
    assert not missing, f"{document.name}: examples without a ```text output block: {missing}"
    paths = []
    for k, (code, _, _) in enumerate(found):
        paths.append(tmp_path / f"example_{k}.py")
        paths[-1].write_text(code, encoding="utf-8")
    env = {**os.environ, "DENSECONTACT_PROGRESS": "0", "PYTHONWARNINGS": "ignore"}
    done = subprocess.run([sys.executable, "-c", RUNNER, *map(str, paths)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    printed = json.loads(done.stdout.strip().splitlines()[-1])
    problems = [f"example {k} ({code.splitlines()[0]!r}): {problem}"
                for k, ((code, expected, rtol), output) in enumerate(zip(found, printed))
                for problem in mismatches(expected, output, rtol)]
    assert not problems, "\n".join(problems)
