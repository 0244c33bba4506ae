"""The front-door functions document themselves in numpydoc, with examples that run.

Each object below has a docstring with the numpydoc sections ``Parameters``, ``Returns`` (a
class has none: numpydoc's guide lists every section but Returns for a class docstring) and
``Examples``, each a title over a line of as many dashes. Its examples run under
:mod:`doctest` (``NORMALIZE_WHITESPACE | ELLIPSIS``) and every printed output is compared;
an object whose optional extra is not installed has its examples skipped, with the reason.
At least one example of each object really runs: an example marked ``+SKIP`` (rendering
with open3d's offscreen renderer, minutes of work) sits beside one that does not.
"""

from __future__ import annotations

import doctest
import importlib
import importlib.util
import inspect
import re

import pytest

# (public name, optional package its examples need or None)
OBJECTS = [
    ("camsmooth.read", None),
    ("camsmooth.write", None),
    ("camsmooth.fit", None),
    ("camsmooth.fit_many", None),
    ("camsmooth.PosePath.sample", None),
    ("camsmooth.PosePath.retiming", None),
    ("camsmooth.lift", None),
    ("camsmooth.Trajectory", None),
    ("camsmooth.evaluation.evaluate", None),
    ("camsmooth.evaluation.associate", None),
    ("camsmooth.preview.preview", "open3d"),
    ("camsmooth.preview.record", "rerun"),
    ("camsmooth.apriltag.detect_trajectory", "cv2"),
    ("camsmooth.synth.make_scene", None),
    ("camsmooth.synth.noise.apply_noise", None),
    ("camsmooth.flythrough.horizon.level_horizon", None),
    ("camsmooth.report.build_report", None),
    ("camsmooth.demo.run_demo", None),
]
NAMES = [name for name, _ in OBJECTS]
FLAGS = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS
# numpydoc's order of sections (https://numpydoc.readthedocs.io/en/latest/format.html)
ORDER = ["Parameters", "Returns", "Yields", "Receives", "Other Parameters", "Raises", "Warns",
         "Warnings", "See Also", "Notes", "References", "Examples"]


def _resolve(name: str) -> object:
    """The object a dotted public name stands for: the longest importable module, then
    attributes (``camsmooth.PosePath.sample`` is an attribute of an attribute)."""
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(name)


def _sections(doc: str) -> list[str]:
    """The numpydoc section titles of ``doc``: a line over a line of as many dashes."""
    lines = inspect.cleandoc(doc).splitlines()
    return [title.strip() for title, rule in zip(lines, lines[1:])
            if title.strip() and re.fullmatch(r"-+", rule.strip())
            and len(rule.strip()) == len(title.strip())]


@pytest.mark.parametrize("name", NAMES)
def test_docstring_has_the_numpydoc_sections(name):
    obj = _resolve(name)
    doc = inspect.getdoc(obj) or ""
    summary = doc.splitlines()[0] if doc else ""
    assert summary.strip() and summary.rstrip().endswith("."), f"{name}: no one-line summary: {summary!r}"
    found = _sections(doc)
    wanted = ["Parameters", "Examples"] if inspect.isclass(obj) else ["Parameters", "Returns", "Examples"]
    missing = [s for s in wanted if s not in found]
    assert not missing, f"{name}: no {', '.join(missing)} section (found: {', '.join(found) or 'none'})"
    known = [s for s in found if s in ORDER]
    assert known == sorted(known, key=ORDER.index), f"{name}: sections out of numpydoc's order: {found}"


def test_sections_are_recognised_only_with_a_matching_rule():
    """The section reader itself: a title needs a rule of its own length under it."""
    doc = "Summary.\n\nParameters\n----------\nx : int\n\nReturns\n---\nint\n\nExamples\n--------\n"
    assert _sections(doc) == ["Parameters", "Examples"]


def test_a_wrong_output_fails_under_these_flags():
    """ELLIPSIS and NORMALIZE_WHITESPACE still compare what an example prints."""
    def example():
        """
        >>> round(0.1 + 0.2, 6)
        0.4
        >>> print("1 2")
        1 ... 3
        """
    test = doctest.DocTestFinder().find(example, "example", globs={})[0]
    result = doctest.DocTestRunner(optionflags=FLAGS).run(test, out=lambda text: None)
    assert (result.failed, result.attempted) == (2, 2)


@pytest.mark.parametrize("name, extra", OBJECTS)
def test_examples_run(name, extra):
    if extra is not None and importlib.util.find_spec(extra) is None:
        pytest.skip(f"{name}: its examples need the optional package {extra}, which is not installed")
    obj = _resolve(name)
    # recurse=False: a class's own examples, not its methods'; empty globals: each example
    # imports what it uses, as a reader pasting it would have to.
    tests = doctest.DocTestFinder(recurse=False).find(obj, name, globs={})
    assert tests and tests[0].examples, f"{name}: no examples"
    report: list[str] = []
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    attempted = failed = 0
    for test in tests:
        result = runner.run(test, out=report.append, clear_globs=True)
        attempted += result.attempted
        failed += result.failed
    assert failed == 0, f"{name}: {failed} of {attempted} examples failed\n" + "".join(report)
    assert attempted > 0, f"{name}: every example is skipped; at least one must run"
