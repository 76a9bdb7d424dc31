# SPDX-License-Identifier: Apache-2.0
"""Distributed training under torchrun: 2 ranks over loopback (gloo) train a few steps with
all-reduced gradients and stay bit-identical; rank 0 alone logs and checkpoints; the run resumes
with another world size."""
import os
import subprocess
import sys

import pytest
import torch
import yaml

from spvloc_train import data as data_mod
from spvloc_train import train as train_mod

try:
    data_mod.import_binding()
except ImportError as e:  # pragma: no cover - CI builds the module
    pytest.skip(f"spvloc_py not built: {e}", allow_module_level=True)


def launch(tmp_path, nproc, *args):
    """torchrun --standalone --nproc_per_node NPROC -m spvloc_train.train ARGS. Debian's torch
    1.13 under Python 3.11 needs --redirects/--tee other than their default 0 (docs/scale.md)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join(sys.path)}
    run = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone",
         f"--nproc_per_node={nproc}", "--redirects", "1", "--tee", "1", "-m", "spvloc_train.train", *map(str, args)],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return run


def test_two_ranks_train_identically_and_resume_alone(tmp_path):
    cfg = train_mod.load_config(os.path.join(os.path.dirname(__file__), "..", "configs",
                                             "mini.yaml"))
    cfg["data"].update(val_homes=1, val_queries_per_home=2, val_grid_step_m=2.0, val_testset="",
                       queries_per_home=2)
    cfg["train"].update(batch_size=2, steps=3, log_every=1, val_every=3, ckpt_every=2,
                        threads=1, prefetch=False)
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    launch(tmp_path, 2, "--config", config, "--out", out)
    log = (out / "train.log").read_text()
    assert "world size 2 (gloo; 2 queries per rank, 4 per step)" in log
    # check_replicas compared the ranks' parameters bit for bit at step 2 (and 3).
    assert "step 2: parameters identical on all 2 ranks" in log
    assert log.count("validation at step 3") == 1  # rank 0 only
    ck = torch.load(out / "last.pt", map_location="cpu")
    assert ck["step"] == 3
    # Rank 1 drew other batches than rank 0 (its own RNG stream).
    a = data_mod.OnlineBatches(train_mod.data_config(cfg), 128, 2, 42, rank=0)
    b = data_mod.OnlineBatches(train_mod.data_config(cfg), 128, 2, 42, rank=1)
    assert a.home_seeds(0) != b.home_seeds(0)
    # Resumed by a single process for 2 more steps.
    launch(tmp_path, 1, "--config", config, "--out", out, "--resume", "--steps", 5)
    log = (out / "train.log").read_text()
    assert "resumed from" in log and "world size 1" in log
    assert torch.load(out / "last.pt", map_location="cpu")["step"] == 5
