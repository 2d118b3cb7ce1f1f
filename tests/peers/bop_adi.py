"""ADD-S by the BOP toolkit's own pose_error.adi (../shared/external/bop-toolkit, MIT) for the
pose pairs and model points given as JSON on stdin; prints the errors (mm in, mm out)."""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "external", "bop-toolkit"))
import numpy as np  # noqa: E402
from bop_toolkit_lib import pose_error  # noqa: E402

cases = json.load(sys.stdin)
out = []
for c in cases:
    pts = np.array(c["points"], dtype=float)
    R_e, t_e = np.array(c["R_est"]), np.array(c["t_est"]).reshape(3, 1)
    R_g, t_g = np.array(c["R_gt"]), np.array(c["t_gt"]).reshape(3, 1)
    out.append(float(pose_error.adi(R_e, t_e, R_g, t_g, pts)))
print(json.dumps(out))
