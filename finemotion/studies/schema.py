"""The one schema of study files, scenario files and campaign files alike, in one place.

Its parts, each a module of its own, one way round (each imports only those above it):

- [`sections`][finemotion.studies.sections]: the section tables (every key, its check and
  default; the kinds and their keys);
- [`values`][finemotion.studies.values]: the small type language of values (the named checks
  and their bounds), and the structural bounds of a file;
- [`files`][finemotion.studies.files]: where study files are, and the reading of one;
- [`scenario`][finemotion.studies.scenario]: one scenario,
  [`Scenario`][finemotion.studies.scenario.Scenario], and dotted changes to it (its
  ``[hardware]`` section read by [`devices`][finemotion.studies.devices], its surface and path
  built by [`geometry`][finemotion.studies.geometry]);
- [`distributions`][finemotion.studies.distributions]: the ``[vary]`` entries;
- [`study`][finemotion.studies.study]: [`Study`][finemotion.studies.Study], its tasks and
  its runs;
- [`loading`][finemotion.studies.loading]: a file into a study
  ([`load_study`][finemotion.studies.load_study]).

Reading a file loads no arm; an unknown key, a wrong type, a missing field or an impossible
value raises a [`ConfigError`][finemotion.ConfigError] naming the key, the value and what is
allowed, before anything is built or run.
"""

from __future__ import annotations

from finemotion.studies.distributions import DISTRIBUTIONS, Distribution
from finemotion.studies.files import list_studies
from finemotion.studies.loading import load_study, parse_study
from finemotion.studies.scenario import Scenario, apply_changes, parse_scenario
from finemotion.studies.sections import (
    CONTROLLER_KINDS,
    PATH_KEYS,
    PATH_KINDS,
    PUSH_KEYS,
    STABILIZER_KEYS,
    STABILIZER_KINDS,
    SURFACE_KEYS,
    SURFACE_KINDS,
)
from finemotion.studies.study import Run, Study, Task
from finemotion.studies.values import (
    MAX_DEPTH,
    MAX_DURATION,
    MAX_FORCE,
    MAX_LENGTH,
    MAX_MAGNITUDE,
    MAX_PAYLOAD,
    MAX_SAMPLES,
    MAX_SPEED,
    SCALE_RANGE,
)

__all__ = [
    "CONTROLLER_KINDS",
    "DISTRIBUTIONS",
    "MAX_DEPTH",
    "MAX_DURATION",
    "MAX_FORCE",
    "MAX_LENGTH",
    "MAX_MAGNITUDE",
    "MAX_PAYLOAD",
    "MAX_SAMPLES",
    "MAX_SPEED",
    "PATH_KEYS",
    "PATH_KINDS",
    "PUSH_KEYS",
    "SCALE_RANGE",
    "STABILIZER_KEYS",
    "STABILIZER_KINDS",
    "SURFACE_KEYS",
    "SURFACE_KINDS",
    "Distribution",
    "Run",
    "Scenario",
    "Study",
    "Task",
    "apply_changes",
    "list_studies",
    "load_study",
    "parse_scenario",
    "parse_study",
]
