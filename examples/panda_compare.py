"""All six controllers on the Panda with a 30 % wrong nominal model, friction and a disturbance.

Run: python examples/panda_compare.py   (same as the `ftnn compare` command in the README)
"""

import numpy as np

from ftnn.analysis import metrics
from ftnn.analysis.comparison import COMPARE_DEFAULT
from ftnn.scenario import Scenario, run

base = Scenario(robot="panda", duration=5.0, perturb=0.3, seed=0, friction="explicit",
                viscous=0.1, coulomb=0.5, disturbance={"type": "sine", "amplitude": 0.5})
print(f"{'controller':16s} {'IAE':>8s} {'ITAE':>8s} {'ISV':>9s} {'RMS>1s':>8s} {'max|τ|':>8s}")
for name in COMPARE_DEFAULT:
    m = metrics.summary(run(base.replace(controller=name)), settle=1.0)
    rms = np.sqrt(np.mean(np.square(m["rms_error"])))
    print(f"{name:16s} {sum(m['iae']):8.4f} {sum(m['itae']):8.4f} {sum(m['isv']):9.4g} "
          f"{rms:8.2e} {max(m['max_torque']):8.1f}")
