"""Every equation label, section and verification test the code and docs cite exists in docs/.

Citations look like ``docs/model.md (M-31)``, ``docs/fem.md §1.4–1.6``, ``docs/fem.md §6 test 2e``
or ``§3, item 1``; a bare equation label such as ``(S-5)`` is model.md's (labels are unique across
the documents). Read from every tracked source and Markdown file.
"""

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DOCUMENTS = ("model", "fem", "dem", "validation")
SOURCE_SUFFIXES = {".py", ".md", ".cpp", ".h"}

LABEL = re.compile(r"(?<![\w-])([SMBP]-\d+[a-z]?)(?![\w-])")
DEFINITION = re.compile(r"^((?:\([SMBP]-\d+[a-z]?\)(?:\s*=\s*)?)+)")
NUMBER = r"\d+(?:\.\d+)*"
SECTIONS = re.compile(
    rf"(?<![\w/])(?:docs/)?({'|'.join(DOCUMENTS)})\.md`*\)?"
    rf"((?:\s*(?:,|and)?\s*§\s?{NUMBER}(?:\s*[-–]\s*§?\s?{NUMBER})?)+)"
    rf"(?:,?\s+(test|item)\s+(\d+[a-z]?))?")
HEADING = re.compile(rf"^#{{2,4}}\s+({NUMBER})\.?\s", re.MULTILINE)


def sources():
    """(name, text) of every tracked source and Markdown file (the working-tree versions)."""
    try:
        listed = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others",
                                 "--exclude-standard"], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    for name in sorted(set(listed.decode().split("\0"))):
        path = ROOT / name
        if name and path.suffix in SOURCE_SUFFIXES and path.is_file() and path != Path(__file__).resolve():
            yield name, path.read_text(encoding="utf-8")


def defined_labels():
    """Labels that docs/model.md defines: those opening a line (equation, list item, table cell)."""
    labels = set()
    for line in (DOCS / "model.md").read_text(encoding="utf-8").splitlines():
        stripped = line.strip().lstrip("-|*# ").lstrip("*")
        match = DEFINITION.match(stripped)
        if match:
            labels.update(LABEL.findall(match.group(1)))
    return labels


def section_text(document):
    """{section number: its text up to the next heading of the same or a higher level}."""
    text = (DOCS / f"{document}.md").read_text(encoding="utf-8")
    headings = list(HEADING.finditer(text))
    sections = {}
    for k, heading in enumerate(headings):
        depth = heading.group(0).index(" ")
        end = next((h.start() for h in headings[k + 1:] if h.group(0).index(" ") <= depth), len(text))
        sections[heading.group(1)] = text[heading.start():end]
    return sections


def citations():
    """(where, document, section, kind, id) of every section citation."""
    for name, text in sources():
        for m in SECTIONS.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            for number in re.findall(NUMBER, m.group(2)):
                yield f"{name}:{line}", m.group(1), number, m.group(3), m.group(4)


def test_the_model_defines_the_labels_it_promises():
    labels = defined_labels()
    assert {f"S-{k}" for k in range(1, 10)} <= labels
    assert {"M-31", "M-33", "M-36", "M-45a", "P-1", "B-1", "B-7"} <= labels


def test_every_cited_equation_label_is_defined_in_docs_model():
    labels = defined_labels()
    missing = sorted({f"{name}: {label}" for name, text in sources() for label in LABEL.findall(text)
                      if label not in labels})
    assert not missing, "\n".join(missing)


def test_every_cited_section_and_test_exists_in_docs():
    sections = {document: section_text(document) for document in DOCUMENTS}
    missing = []
    for where, document, number, kind, ident in citations():
        if number not in sections[document]:
            missing.append(f"{where}: docs/{document}.md §{number}")
        elif ident is not None:
            body = sections[document][number]
            pattern = rf"\*\*{ident}\*\*" if ident[-1].isalpha() else rf"(?m)^\s*{ident}\. "
            if not re.search(pattern, body):
                missing.append(f"{where}: docs/{document}.md §{number} {kind} {ident}")
    assert not missing, "\n".join(missing)


def test_the_citation_reader_sees_ranges_lists_and_tests():
    found = [m.groups() for m in SECTIONS.finditer(
        "(docs/model.md §3-§5), fem.md §1.4–1.6, ``dem.md`` §2.1, docs/fem.md §6 test 2e, fem.md §3, item 1")]
    assert [(d, re.findall(NUMBER, s), i) for d, s, _, i in found] == [
        ("model", ["3", "5"], None), ("fem", ["1.4", "1.6"], None), ("dem", ["2.1"], None),
        ("fem", ["6"], "2e"), ("fem", ["3"], "1")]


def test_nothing_cites_the_design_notes_outside_the_repository():
    outside = [name for name, text in sources() if "shared/design" in text]
    assert not outside
