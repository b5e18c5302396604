"""The simulator's rows do not depend on which BLAS kernels the CPU gets: one closed-loop episode run in
a subprocess on OpenBLAS's oldest x86 kernels (OPENBLAS_CORETYPE=Prescott: no FMA, no AVX) gives the same
bits as on this machine's own. Before the fit, the optimiser's sums and the camera rotation stopped using
BLAS, the rows of seed 0 differed between an AVX-512 and an AVX2 machine (tests/bench/golden_rows.json
failed on the second)."""

import json
import os
import subprocess
import sys

SCRIPT = """
import json
from agrnav.sim.episode import EpisodeConfig, run_episode
from agrnav.sim.methods import make_method
from agrnav.world.generators import make_world
m = run_episode(make_world("corridor", 0), make_method("agrnav_nopred"), EpisodeConfig(timeout_s=8.0), seed=0).metrics
print(json.dumps({k: m[k] for k in ("outcome", "replans", "time_s", "path_length_m", "energy_j", "max_height_m")}))
"""


def _run(coretype):
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    if coretype:
        env["OPENBLAS_CORETYPE"] = coretype
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_episode_is_bit_identical_on_other_blas_kernels():
    here, old = _run(None), _run("Prescott")
    assert here["replans"] > 3 and here["path_length_m"] > 5.0  # a real episode, not an early stop
    assert here == old
