"""Fixtures: real motion from the library (the InterHuman-layout fixture built by
`physiinter dataset build --raw`), the library's skeleton and markers."""
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

from training import losses as L
from training.skeleton import ROOT, _binary, load_markers, load_skeleton


@pytest.fixture(scope="session")
def kin():
    return L.Kinematics(load_skeleton(), load_markers())


@pytest.fixture(scope="session")
def gt(tmp_path_factory):
    """[B, 2, F, 264] ground-truth motion (p, v, r consistent, as the library writes it)."""
    out = tmp_path_factory.mktemp("ds") / "d.npz"
    subprocess.run([_binary(), "dataset", "build", str(ROOT / "tests/fixtures/interhuman"), "-o", str(out), "--raw"],
                   check=True, capture_output=True)
    z = np.load(out)
    f = int(z["lengths"].min())
    return torch.from_numpy(z["motion"][:, :, :f].copy())
