"""OpenSim storage (``.sto``) files of a run, to load a limbsim trajectory in OpenSim's tools.

Format (OpenSim Storage, version 1): a header of ``key=value`` lines ended by ``endheader``,
then a tab-separated table whose first column is ``time``. Angles are written in degrees and
the header says so (``inDegrees=yes``). Columns are the model's coordinates, named after the
joints as in the exported ``.osim``/MJCF models, then their speeds (``<joint>_speed``, deg/s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from limbsim.result import Result


def write_sto(result: Result, path: str | Path, name: str = "limbsim_trajectory") -> Path:
    """Write the joint angles and speeds of ``result`` as an OpenSim storage file."""
    path = Path(path)
    names = ["time"] + list(result.joints) + [f"{j}_speed" for j in result.joints]
    data = np.column_stack([result.t] + [result[f"{j}_deg"] for j in result.joints]
                           + [result[f"{j}_vel_deg_s"] for j in result.joints])
    header = (f"{name}\nversion=1\nnRows={data.shape[0]}\nnColumns={data.shape[1]}\n"
              "inDegrees=yes\nendheader\n" + "\t".join(names) + "\n")
    with path.open("w") as fh:
        fh.write(header)
        np.savetxt(fh, data, delimiter="\t", fmt="%.12g")
    return path
