"""NNFTC driving a MuJoCo model by hand: the loop you would write around your own simulator."""

import mujoco
import numpy as np

from ftnn.controllers import make_controller
from ftnn.model.uncertainty import perturb
from ftnn.plants.mujoco import mjcf
from ftnn.references.trajectories import Sinusoid
from ftnn.robot import load_robot
from ftnn.simulation.external import ExternalLoop

robot = load_robot("panda")  # your MJCF would do; here the Panda as ftnn loads it
model = mujoco.MjModel.from_xml_string(mjcf(robot.model, h=1e-3))  # RK4, 1 ms, no contacts
data = mujoco.MjData(model)
reference = Sinusoid(amplitude=np.full(7, 0.3), omega=2.0, offset=robot.home())
controller = make_controller("nnftc", perturb(robot.model, 0.2, seed=0), control_dt=1e-3,
                             effort_limit=robot.effort_limit)  # the limits, given once
loop = ExternalLoop(controller, reference, duration=2.0)  # plans the network on the reference
data.qpos[:] = reference.evaluate(0.0)[0]
errors = []
for k in range(2000):  # one control period per MuJoCo step
    t = k * model.opt.timestep
    data.qfrc_applied[:] = loop.torque(t, data.qpos, data.qvel)  # joint angles in, torque out
    mujoco.mj_step(model, data)
    errors.append(data.qpos - reference.evaluate(t + model.opt.timestep)[0])
rms = np.sqrt(np.mean(np.square(errors[1000:]), axis=0))
print("RMS tracking error over the last second [rad]:", np.array2string(rms, precision=2))
