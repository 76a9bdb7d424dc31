"""spvloc_train: the PyTorch side of spvloc (model, losses, weight export and conversion)."""
