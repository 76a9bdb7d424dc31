# Mini model (docs/networks.md) trained on procedurally generated homes, 2 CPU cores.
# PYTHONPATH=python /usr/bin/python3 -m spvloc_train.train --config python/configs/mini.yaml --out runs/mini
model: mini
seed: 42
data:
  train_seed_start: 0
  train_homes: 1000000        # training homes: seeds [0, 1e6)
  val_seed_start: 10000000    # validation homes: seeds [1e7, 1e7 + val_homes), disjoint
  val_homes: 16
  val_queries_per_home: 8
  val_grid_step_m: 1.2        # reference grid of each validation home (absolute z)
  val_grid_height_m: 1.4
  furnished_prob: 0.5
  fov_deg: [45, 135]
  pitch_range_deg: 10
  roll_range_deg: 10
  valid_yaw: true
  capture_height_m: [1.2, 1.8]
  near_samples: 4
  far_samples: 1
  pano_offsets_m: [1.4, 1.4, 0.3]
  filter_samples: true
  # Beyond the reference (model issue, docs/training.md "Training for the test's decision"):
  photo_size: 256             # photo rendered at 256² and resized to 128² with antialiasing
  fov_focus_prob: 0.5         # half the queries at FoV 75-105°, the rest 45-135°
  fov_focus_deg: [75, 105]
  home_max_rooms: 16          # training homes of 1-16 rooms (the test homes: 1-10)
  plain_finish_prob: 0.5      # half the homes in real apartments' plain finish (on since run 6's step 22,000)
  fill_light_prob: 0.5        # half the query photos with extra bounce light in [0, 1] (on since step 42,750)
  sun_prob: 0.5               # half with sunlight through the windows in [0, 6] (on since step 49,000)
  window_light_prob: 0.5      # half with daylight from the windows in [0, 2] (on since step 49,000)
  glass_door_prob: 0.5        # half with glass doors, a share of the doors in [0, 1] (on since step 59,000)
  queries_per_home: 4         # 2 homes x 4 queries: wrong-room negatives between them
  val_testset: validation/testset_90_10_10  # scripts/make_testset.sh 40000000 validation
train:
  batch_size: 8               # queries per step (x5 reference panoramas)
  steps: 20000
  lr: 2.5e-4
  milestones: [0.48, 0.72]    # reference MultiStepLR: epochs 12 and 18 of 25
  gamma: 0.5
  threads: 2
  augment: true
  log_every: 20
  val_every: 1500
  ckpt_every: 250
  decoder_loss: true
  prefetch: true              # synthesise batch n+1 in a thread while batch n trains
  channels_last: true         # NHWC activations (2x faster mini steps on CPU)
  bf16: true                  # bfloat16 autocast forward (2.1x faster steps on AVX512-BF16)
  negative_weight: 1.0        # focal loss of the wrong-room pairs, weighted like classification
  ranking_weight: 0.5         # InfoNCE over each query's panoramas (max-anchor logits)
  ranking_temperature: 1.0
  mask_pairs_per_query: 2     # viewport-mask loss on 2 of the 5 pairs per query (1.35x faster steps)
  photo_augment: true         # vignetting, sensor noise, white balance, tone curve, JPEG after the reference's
