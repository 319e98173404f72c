"""The main entry points carry a short example, and each example runs and prints what it says."""

from __future__ import annotations

import doctest

import matplotlib
import pytest

import finemotion as fm
from finemotion import plot, studies, viz

ENTRY_POINTS = {
    "paper_arm": fm.paper_arm,
    "Robot": fm.Robot,
    "Robot.from_urdf": fm.Robot.from_urdf,
    "Robot.from_example": fm.Robot.from_example,
    "Robot.slotine_li_regressor": fm.Robot.slotine_li_regressor,
    "Constraint": fm.Constraint,
    "plan_on_surface": fm.plan_on_surface,
    "FineMotionController": fm.FineMotionController,
    "design_gains": fm.design_gains,
    "simulate": fm.simulate,
    "SimulationResult.outcome": fm.SimulationResult.outcome,
    "Hardware": fm.Hardware,
    "studies.load_study": studies.load_study,
    "studies.run_study": studies.run_study,
    "plot.plot_clearance": plot.plot_clearance,
    "viz.animate": viz.animate,
}


@pytest.mark.parametrize("name", list(ENTRY_POINTS))
def test_the_entry_point_has_an_example_that_runs_as_written(name):
    docstring = ENTRY_POINTS[name].__doc__ or ""
    assert "Examples:" in docstring
    examples = doctest.DocTestParser().get_examples(docstring)
    assert len(examples) >= 2, name
    assert any(e.want for e in examples), f"{name}'s example shows no output"
    test = doctest.DocTestParser().get_doctest(docstring, {}, name, None, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    backend = matplotlib.get_backend()
    try:
        outcome = runner.run(test, out=lambda text: print(text, end=""))
    finally:
        matplotlib.use(backend)
    assert outcome.failed == 0, f"{name}: {outcome.failed} of {outcome.attempted} lines differ"
