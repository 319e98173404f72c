"""Studies: the one place that turns a description into runs, rows and reports.

- [`schema`][finemotion.studies.schema]: the one schema of scenario and campaign files
  ([`load_study`][finemotion.studies.load_study], [`Study`][finemotion.studies.Study]);
- [`build`][finemotion.studies.build]: the one factory, from a scenario to the arm, the true
  arm, the task, the trajectory, the controllers and the plant;
- [`runner`][finemotion.studies.runner]: the one runner
  ([`run_study`][finemotion.studies.run_study]), whose rows carry
  the one verdict, [`SimulationResult.outcome`][finemotion.SimulationResult.outcome];
- [`executors`][finemotion.studies.executors]: the one executor layer (local pool, Dask);
- [`journal`][finemotion.studies.journal]: the fingerprinted journal that lets a campaign resume;
- [`report`][finemotion.studies.report] and [`paper`][finemotion.studies.paper]: what ``finemotion
  run``, ``finemotion campaign`` and ``finemotion reproduce`` write.
"""

from finemotion.studies.build import (
    Setup,
    build_controller,
    build_hardware,
    build_plant,
    build_setup,
    build_stabilizer,
)
from finemotion.studies.executors import EXECUTORS, open_executor
from finemotion.studies.outputs import output_folder
from finemotion.studies.paper import judge_claims, paper_study, reproduce
from finemotion.studies.report import CAMPAIGN_FORMATS, write_campaign_outputs, write_run_outputs
from finemotion.studies.runner import (
    ROW_COLUMNS,
    ROW_STATUSES,
    StudyResult,
    execute,
    run_one,
    run_study,
    wilson_interval,
)
from finemotion.studies.schema import (
    CONTROLLER_KINDS,
    DISTRIBUTIONS,
    PUSH_KEYS,
    Run,
    Scenario,
    Study,
    list_studies,
    load_study,
    parse_scenario,
    parse_study,
)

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
