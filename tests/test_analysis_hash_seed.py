"""The derived analysis reads the same under every string-hash seed: its statements (e.g. the
collected ds/dt of the seed-000 TDE laws) do not follow the iteration order of a set of symbols."""
import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("law", ["gtestd_tde_gfoftsmc_mfipidc"])
def test_inspect_is_the_same_under_two_hash_seeds(tmp_path, law):
    outs = []
    for seed in ("0", "3"):  # seeds that gave two spellings of ds/dt when the symbols were collected in set order
        env = dict(os.environ, PYTHONHASHSEED=seed, SMCGEN_CACHE=str(tmp_path / f"cache{seed}"))
        r = subprocess.run([sys.executable, "-m", "smcgen", "inspect", law, "--json"], env=env, capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        outs.append(r.stdout)
    assert "ds/dt = " in outs[0]
    assert outs[0] == outs[1]
