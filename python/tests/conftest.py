"""pytest setup: single-threaded torch (the machine's cores are shared) and the package path."""

import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
torch.set_num_threads(1)

