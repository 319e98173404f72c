"""Studies: the one place that turns a description into runs, rows and reports.

- the schema of scenario and campaign files ([`schema`][finemotion.studies.schema] gathers
  it): the section tables ([`sections`][finemotion.studies.sections]), the type language
  of their values ([`values`][finemotion.studies.values]), one scenario
  ([`scenario`][finemotion.studies.scenario]), the drawn entries
  ([`distributions`][finemotion.studies.distributions]), the study and its runs
  ([`study`][finemotion.studies.study]), the files ([`files`][finemotion.studies.files],
  [`loading`][finemotion.studies.loading]: [`load_study`][finemotion.studies.load_study]);
  reading a file loads no arm;
- [`build`][finemotion.studies.build]: the one factory, from a scenario to the arm, the true
  arm, the task, the trajectory, the controllers and the plant, and the checks that need the
  arm;
- [`runner`][finemotion.studies.runner]: the one runner
  ([`run_study`][finemotion.studies.run_study]), whose rows carry
  the one verdict, [`SimulationResult.outcome`][finemotion.SimulationResult.outcome];
- [`executors`][finemotion.studies.executors]: the one executor layer (local pool, Dask);
- [`journal`][finemotion.studies.journal]: the fingerprinted journal that lets a campaign resume;
- [`report`][finemotion.studies.report], [`figures`][finemotion.studies.figures] and
  [`paper`][finemotion.studies.paper]: what ``finemotion run``, ``finemotion campaign`` and
  ``finemotion reproduce`` write.
"""

from finemotion.studies.build import (
    Setup,
    build_controller,
    build_hardware,
    build_plant,
    build_setup,
    build_stabilizer,
)
from finemotion.studies.distributions import DISTRIBUTIONS
from finemotion.studies.executors import EXECUTORS, open_executor
from finemotion.studies.files import list_studies
from finemotion.studies.loading import load_study, parse_study
from finemotion.studies.outputs import output_folder
from finemotion.studies.paper import judge_claims, paper_study, reproduce
from finemotion.studies.report import CAMPAIGN_FORMATS, write_campaign_outputs, write_run_outputs
from finemotion.studies.runner import (
    ROW_COLUMNS,
    ROW_STATUSES,
    StudyResult,
    check_runs,
    execute,
    run_one,
    run_study,
    wilson_interval,
)
from finemotion.studies.scenario import Scenario, parse_scenario
from finemotion.studies.sections import CONTROLLER_KINDS, PUSH_KEYS
from finemotion.studies.study import Run, Study

__all__ = [
    "CAMPAIGN_FORMATS",
    "CONTROLLER_KINDS",
    "DISTRIBUTIONS",
    "EXECUTORS",
    "PUSH_KEYS",
    "ROW_COLUMNS",
    "ROW_STATUSES",
    "Run",
    "Scenario",
    "Setup",
    "Study",
    "StudyResult",
    "build_controller",
    "build_hardware",
    "build_plant",
    "build_setup",
    "build_stabilizer",
    "check_runs",
    "execute",
    "judge_claims",
    "list_studies",
    "load_study",
    "open_executor",
    "output_folder",
    "paper_study",
    "parse_scenario",
    "parse_study",
    "reproduce",
    "run_one",
    "run_study",
    "wilson_interval",
    "write_campaign_outputs",
    "write_run_outputs",
]
