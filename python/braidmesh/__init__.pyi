"""braidmesh from Python (type stubs of the public package)."""

import os
from typing import Any, Dict, Optional, Union

import numpy.typing as npt

from ._braidmesh import (
    PAPER_CASE as PAPER_CASE,
    RunResult as RunResult,
    Scene as Scene,
    SceneError as SceneError,
    __version__ as __version__,
    run as run,
)

__all__ = ["PAPER_CASE", "RunResult", "Scene", "SceneError", "run", "sweep", "__version__"]

def sweep(
    path: Union[str, "os.PathLike[str]"],
    jobs: int = 0,
    *,
    as_frame: Optional[bool] = None,
) -> Union[Dict[str, npt.NDArray[Any]], Any]:
    """Run a sweep file in memory with ``jobs`` threads (0: all cores): the columns of
    ``braidmesh sweep``'s ``points.csv``, rows in index order. A pandas ``DataFrame`` when
    pandas is installed (or ``as_frame=True``), else a dict of numpy arrays. Raises
    ``SceneError`` for an invalid sweep file or base scene."""
