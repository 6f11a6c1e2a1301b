"""The specimen calibrated by GrainLearning at smoke resolution, with the package's contract and nothing else.

From the repository root, in GrainLearning's venv (make gl-venv): .venv-gl/bin/python docs/grainlearning_specimen.py
"""
import os
import sys

sys.path.insert(0, os.getcwd())
from grainlearning import BayesianCalibration  # noqa: E402
from grainlearning.dynamic_systems import IODynamicSystem  # noqa: E402
from calibration import grainlearning as gl  # noqa: E402

results = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "results")
out = os.path.join(results, "calibration", "specimen-docs")
os.makedirs(out, exist_ok=True)
os.chdir(out)  # GrainLearning writes its tables in the working folder
c = gl.CONTRACTS["specimen"]
calibration = BayesianCalibration.from_dict({
    "num_iter": 1, "callback": gl.callback(c, "smoke", results), "threads": 1,
    "system": {"system_type": IODynamicSystem, **c.system(out, num_samples=4)},
    "inference": {"Bayes_filter": {"ess_target": 0.3}, "sampling": {"max_num_components": 1}}})
calibration.run()
print(gl.posterior(calibration)["parameters"])
