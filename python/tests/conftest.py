"""pytest setup: single-threaded torch (the machine's cores are shared) and the package path."""

import os
import sys

import torch

# Appended, so that PYTHONPATH=<build>/python keeps its built spvloc package ahead of the
# sources' python/spvloc (which lacks the compiled spvloc._core).
sys.path.append(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
torch.set_num_threads(1)

