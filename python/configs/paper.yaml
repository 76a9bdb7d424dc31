# The paper's network (EfficientNetV2-S / DenseNet-121, docs/networks.md) with the reference's
# training settings (official-spvloc.md section 4): batch 40, Adam 2.5e-4, MultiStepLR 0.5 at
# 12/25 and 18/25 of the run. Far too slow for a CPU; meant for a GPU machine.
model: paper
seed: 42
data:
  train_seed_start: 0
  train_homes: 1000000
  val_seed_start: 10000000
  val_homes: 32
  val_queries_per_home: 8
  val_grid_step_m: 1.2
  val_grid_height_m: 1.4
train:
  batch_size: 40
  steps: 200000
  lr: 2.5e-4
  milestones: [0.48, 0.72]
  gamma: 0.5
  threads: 2
  val_every: 5000
  ckpt_every: 1000
