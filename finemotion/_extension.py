"""The compiled extension ``finemotion._step``, loaded once (private).

Every hot-path class declares its compiled form next to its mathematics: a method
``compiled()`` that returns an object of this extension (a typed struct the C++ step runs),
or ``None`` when the class has none. They all take the extension from here, which imports
nothing of finemotion, so that a stabilizer or a surface can name its compiled form without
importing the loop that runs it ([`finemotion._compiled`][finemotion._compiled]).
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["STEP", "WHY"]


def _load() -> tuple[Any, str]:
    """The extension module and ``""``, or ``None`` and why it cannot be used."""
    import pinocchio as pin  # loads the Pinocchio and Boost libraries the extension links

    try:
        module = importlib.import_module("finemotion._step")
    except ModuleNotFoundError as error:
        if error.name != "finemotion._step":
            raise
        return (
            None,
            "the compiled step is not built (finemotion was installed without a C++ compiler)",
        )
    except ImportError as error:
        return None, f"the compiled step does not load ({error})"
    if pin.__version__ != module.PINOCCHIO_VERSION:
        return None, (
            f"the compiled step was built against Pinocchio {module.PINOCCHIO_VERSION}, "
            f"this is {pin.__version__}: reinstall finemotion"
        )
    return module, ""


STEP, WHY = _load()
"""The extension module (``None`` when it cannot be used) and why not (``""`` when it can)."""
