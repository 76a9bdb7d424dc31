# SPDX-License-Identifier: Apache-2.0
"""The compiled sample synthesis (spvloc_py.make_batch): shapes, invariants, determinism."""
import numpy as np
import pytest
import torch

from spvloc_train import data as data_mod
from spvloc_train import pose as pose_mod

try:
    sp = data_mod.import_binding()
except ImportError as e:  # pragma: no cover - CI builds the module
    pytest.skip(f"spvloc_py not built: {e}", allow_module_level=True)

SEEDS = [11, 12, 13, 14, 15, 16]
K = 5


@pytest.fixture(scope="module")
def batch():
    return sp.make_batch(SEEDS, 2024, threads=2)


def test_shapes_and_dtypes(batch):
    b = len(SEEDS)
    expect = {
        "query_rgb": ((b, 128, 128, 3), np.uint8),
        "query_semantic": ((b, 128, 128), np.uint8),
        "query_normal": ((b, 128, 128, 3), np.float32),
        "fov_rad": ((b,), np.float32),
        "query_position": ((b, 3), np.float32),
        "query_rotation": ((b, 3, 3), np.float32),
        "log_q": ((b, 3), np.float32),
        "pano_semantic": ((b, K, 128, 256), np.uint8),
        "viewport_mask": ((b, K, 128, 256), np.uint8),
        "box": ((b, K, 4), np.float32),
        "box_label": ((b, K), np.int32),
        "delta_t": ((b, K, 3), np.float32),
        "near": ((b, K), np.uint8),
    }
    for name, (shape, dtype) in expect.items():
        assert batch[name].shape == shape, name
        assert batch[name].dtype == dtype, name
    assert list(batch["home_seed"]) == SEEDS
    assert batch["pano_semantic"].max() <= 5 and batch["query_semantic"].max() <= 5
    assert set(np.unique(batch["viewport_mask"])) <= {0, 1}


def test_deterministic_per_seed_and_thread_count():
    a = sp.make_batch(SEEDS[:3], 7, threads=1)
    b = sp.make_batch(SEEDS[:3], 7, threads=2)
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    c = sp.make_batch(SEEDS[:3], 8, threads=2)
    assert not np.array_equal(a["query_position"], c["query_position"])


def test_query_ranges(batch):
    fov = np.degrees(batch["fov_rad"])
    assert np.all((fov >= 45) & (fov <= 135))
    ypr = batch["ypr_deg"]
    assert np.all(np.abs(ypr[:, 1:]) <= 10)
    assert np.allclose(ypr[:, 1:], np.round(ypr[:, 1:]), atol=1e-4)  # integer pitch/roll
    z = batch["query_position"][:, 2]
    assert np.all((z >= 1.2 - 1e-5) & (z <= 1.8 + 1e-5))


def test_filter_holds_for_accepted_queries(batch):
    for sem, ok in zip(batch["query_semantic"], batch["passed_filter"]):
        if not ok:
            continue
        f = np.bincount(sem.ravel(), minlength=6) / sem.size
        assert f[0] < 0.05 and (f[1:] > 0.002).sum() >= 3 and f[4] < 0.7 and f[5] < 0.7
    assert batch["passed_filter"].mean() > 0.5


def test_mask_lies_inside_box(batch):
    w = 256
    masks, boxes, labels = batch["viewport_mask"], batch["box"], batch["box_label"]
    positives = 0
    for i in range(masks.shape[0]):
        for k in range(K):
            m, (x1, y1, x2, y2), lab = masks[i, k], boxes[i, k], labels[i, k]
            rows, cols = np.nonzero(m)
            if lab == 0:
                assert rows.size == 0 and not boxes[i, k].any()
                continue
            positives += 1
            assert rows.min() == y1 and rows.max() == y2
            unwrapped = np.where(cols < x1, cols + w, cols)  # columns left of x1 wrap past W
            assert unwrapped.min() >= x1 and unwrapped.max() <= x2
            assert x2 < 2 * w and (x2 < w or cols.min() < x1)
    assert positives >= masks.shape[0]  # most near samples see the query's view


def test_far_sample_in_other_room_has_empty_mask(batch):
    far = batch["near"] == 0
    other_room = batch["pano_room"] != batch["query_room"][:, None]
    sel = far & other_room
    assert sel.any(), "expected some far samples in another room"
    assert not batch["viewport_mask"][sel].any()
    assert np.all(batch["box_label"][sel] == 0)
    assert not batch["box"][sel].any()


def test_reference_placement(batch):
    q = batch["query_position"][:, None, :]
    p = batch["pano_position"]
    d = q - p
    near = batch["near"].astype(bool)
    assert np.all(near[:, :4]) and not near[:, 4].any()
    # Near: in the query's room, inside the +-1.4 x +-1.4 x +-0.3 m box.
    assert np.all(batch["pano_room"][near] == np.repeat(batch["query_room"], 4))
    assert np.all(np.abs(d[near]) <= np.array([1.4, 1.4, 0.3]) + 1e-5)
    # Far: same height as the query; >= 1.4 m away unless the home is too small.
    assert np.allclose(d[~near][:, 2], 0.0, atol=1e-5)
    assert (np.linalg.norm(d[~near], axis=1) >= 1.4).mean() >= 0.8


def test_targets_consistent_with_poses(batch):
    # delta_t = query - pano in metres, world axes.
    d = batch["query_position"][:, None, :] - batch["pano_position"]
    assert np.allclose(batch["delta_t"], d, atol=1e-5)
    # log_q: half-angle log of R_w2c = (R_cv diag(1, -1, -1))^T, w >= 0.
    r = torch.from_numpy(batch["query_rotation"]).double()
    assert torch.allclose(r @ r.transpose(1, 2), torch.eye(3, dtype=r.dtype).expand_as(r),
                          atol=1e-5)
    w2c = (r @ torch.diag(torch.tensor([1.0, -1.0, -1.0], dtype=r.dtype))).transpose(1, 2)
    log_q = pose_mod.quaternion_log(pose_mod.matrix_to_quaternion(w2c))
    assert np.allclose(log_q.numpy(), batch["log_q"], atol=1e-4)
    # Yaw of the forward axis equals the drawn yaw.
    f = batch["query_rotation"][:, :, 2]
    yaw = np.degrees(np.arctan2(f[:, 0], f[:, 1]))
    diff = (yaw - batch["ypr_deg"][:, 0] + 180) % 360 - 180
    pitch_roll_small = np.abs(batch["ypr_deg"][:, 1]) < 1e-6
    assert np.allclose(diff[pitch_roll_small], 0.0, atol=1e-3)
    assert np.all(np.abs(diff) < 12.0)


def test_query_normals_are_camera_frame(batch):
    sem, n, r = batch["query_semantic"], batch["query_normal"], batch["query_rotation"]
    hit = sem > 0
    assert np.allclose(np.linalg.norm(n[hit], axis=-1), 1.0, atol=1e-4)
    # Normals come from the unclipped geometry (reference section 5), so open passages, void
    # in the semantics, may carry a wall normal: every normal is unit length or zero.
    norm = np.linalg.norm(n, axis=-1)
    assert np.all((np.abs(norm - 1.0) < 1e-4) | (norm == 0.0))
    # Camera frame [right, up, forward] -> OpenCV (x, -y, z) -> world via R.
    cv = n * np.array([1.0, -1.0, 1.0], np.float32)
    world = np.einsum("bij,bhwj->bhwi", r, cv)
    assert np.all(world[sem == 1][:, 2] > 0.99)  # floors face up
    assert np.all(world[sem == 2][:, 2] < -0.99)  # ceilings face down


def test_batch_matches_the_renderers(batch):
    i = 0
    home = sp.Home(SEEDS[i])
    pos = batch["query_position"][i].astype(np.float64)
    yaw, pitch, roll = (float(v) for v in batch["ypr_deg"][i])
    fov = float(np.degrees(batch["fov_rad"][i]))
    sem = home.render_perspective(pos.tolist(), yaw, pitch, roll, fov, 128)
    assert (sem == batch["query_semantic"][i]).mean() > 0.99
    for k in range(K):
        p = batch["pano_position"][i, k].astype(np.float64).tolist()
        pano = home.render_semantic_panorama(p)
        assert (pano == batch["pano_semantic"][i, k]).mean() > 0.99
        mask, box = home.viewport(pos.tolist(), yaw, pitch, roll, fov, 128, p)
        agree = (mask == batch["viewport_mask"][i, k]).mean()
        assert agree > 0.99


def test_grid_positions_lie_in_rooms():
    home = sp.Home(3)
    grid = home.grid(1.0, 1.4)
    assert len(grid) > 0
    for x, y, z in grid:
        assert home.room_at(x, y) >= 0 and z == pytest.approx(1.4)
    # The evaluation's global grid (localize::global_grid): the lattice starts 0.6 m past the
    # minimum corner of the rooms (rounded to millimetres), as the reference's np.arange does.
    lo = np.round(np.asarray(home.bounds[0][:2]) * 1e3) / 1e3
    offsets = (np.asarray(grid)[:, :2] - lo - 0.6) / 1.0
    np.testing.assert_allclose(offsets, np.round(offsets), atol=1e-6)


def test_training_tensors(batch):
    t = data_mod.to_training_tensors(batch, data_mod.QueryAugmentation(True))
    b = len(SEEDS)
    assert t["query"].shape == (b, 3, 128, 128)
    assert t["pano"].shape == (b * K, 1, 128, 256)
    assert t["mask"].shape == (b * K, 128, 256)
    assert t["query_normal"].shape == (b, 3, 128, 128)
    assert t["query_semantic"].dtype == torch.int64
    assert t["near"].dtype == torch.bool and int(t["near"].sum()) == 4 * b
    assert abs(float(t["query"].mean())) < 2.0


def test_home_renderers():
    home = sp.Home(3)
    p = home.panoramas[0]
    rgb = home.render_rgb(p, 30, 0, 0, 90, 64, furnished=True, seed=1)
    assert rgb.shape == (64, 64, 3) and rgb.dtype == np.uint8 and rgb.std() > 5
    assert np.array_equal(rgb, home.render_rgb(p, 30, 0, 0, 90, 64, furnished=True, seed=1))
    pano = home.render_rgb_panorama(p, 32, 64)
    assert pano.shape == (32, 64, 3)
    depth = home.render_panorama(p, 32, 64, kind="depth")
    assert depth.dtype == np.float32 and depth.max() > 0.5
    normal = home.render_panorama(p, 32, 64, kind="normal")
    assert normal.shape == (32, 64, 3)
    with pytest.raises(sp.Error, match="kind"):
        home.render_panorama(p, 32, 64, kind="colour")


def test_rotation_target_matches_the_samples(batch):
    # The test-set loader's pose targets come from the angles, as the samples' own do.
    for ypr, log_q in zip(batch["ypr_deg"], batch["log_q"]):
        np.testing.assert_allclose(sp.rotation_target(*ypr.tolist()), log_q, atol=1e-5)


def test_supersampled_photo_keeps_the_sample_and_is_resized():
    small = sp.make_batch(SEEDS[:3], 7, threads=2)
    big = sp.make_batch(SEEDS[:3], 7, threads=2, photo_size=256)
    assert big["query_rgb"].shape == (3, 256, 256, 3)
    assert big["query_semantic"].shape == (3, 128, 128)
    for k in ("query_position", "fov_rad", "query_semantic", "pano_semantic", "box"):
        np.testing.assert_array_equal(big[k], small[k])  # the photo size draws nothing
    q = data_mod.to_training_tensors(big, None)["query"]
    assert q.shape == (3, 3, 128, 128)
    # The resized photo shows the same picture as the direct 128² render, less aliased.
    a = data_mod.query_to_tensor(big["query_rgb"], 128)
    b = data_mod.query_to_tensor(small["query_rgb"])
    assert float((a - b).abs().mean()) < 0.08
    assert float(a[..., 1:, :].sub(a[..., :-1, :]).abs().mean()) < \
        float(b[..., 1:, :].sub(b[..., :-1, :]).abs().mean())
    with pytest.raises(sp.Error, match="photo_size"):
        sp.make_batch(SEEDS[:1], 7, photo_size=-1)


def test_query_normalisation_matches_the_localizer():
    """normalise_query(query_to_tensor(...)) is what the C++ localizer feeds the network
    (spvloc_py.preprocess_query), for both normalisations; per-image input does not change
    with exposure, contrast or white balance."""
    base = sp.make_batch(SEEDS[:2], 9, threads=2, photo_size=256)["query_rgb"]
    for mode in data_mod.QUERY_NORMALIZATIONS:
        ours = data_mod.normalise_query(data_mod.query_to_tensor(base, 128), mode)
        for i in range(len(base)):
            theirs = torch.from_numpy(sp.preprocess_query(base[i], 128, mode))
            torch.testing.assert_close(ours[i], theirs, atol=2e-4, rtol=1e-4)
    gains = np.array([0.7, 0.85, 0.6])
    changed = np.clip(base.astype(np.float64) * gains + 20, 0, 255).round().astype(np.uint8)
    a = data_mod.normalise_query(data_mod.query_to_tensor(base, 128), "per_image")
    b = data_mod.normalise_query(data_mod.query_to_tensor(changed, 128), "per_image")
    assert float((a - b).abs().mean()) < 0.03
    assert float(a.mean(dim=(2, 3)).abs().max()) < 1e-5
    torch.testing.assert_close(a.std(dim=(2, 3), unbiased=False), torch.ones(2, 3))
    imagenet = [data_mod.normalise_query(data_mod.query_to_tensor(x, 128)) for x in (base, changed)]
    assert float((imagenet[0] - imagenet[1]).abs().mean()) > 0.3
    # A flat photo is not blown up: it becomes 0 everywhere.
    flat = np.full((64, 48, 3), 77, np.uint8)
    np.testing.assert_allclose(sp.preprocess_query(flat, 32, "per_image"), 0.0, atol=1e-4)
    with pytest.raises(sp.Error, match="'query_normalization' is 'gray'"):
        sp.preprocess_query(flat, 32, "gray")
    with pytest.raises(ValueError, match="data.query_normalization 'gray'"):
        data_mod.DataConfig(query_normalization="gray")


def test_fov_focus():
    b = sp.make_batch(SEEDS, 3, fov_focus_prob=1.0, fov_focus_deg=[80.0, 100.0])
    fov = np.degrees(b["fov_rad"])
    assert np.all((fov >= 80 - 1e-4) & (fov <= 100 + 1e-4))
    mixed = np.degrees(sp.make_batch(SEEDS * 4, 3, fov_focus_prob=0.5)["fov_rad"])
    assert np.any((mixed < 75) | (mixed > 105)) and np.all((mixed >= 45) & (mixed <= 135))
    for bad in (dict(fov_focus_prob=1.5), dict(fov_focus_prob=0.5, fov_focus_deg=[100.0, 80.0]),
                dict(fov_focus_deg=[80.0])):
        with pytest.raises(sp.Error, match="fov_focus"):
            sp.make_batch(SEEDS[:1], 3, **bad)


def test_negative_pairs_are_other_rooms_of_the_same_home():
    seeds = [21, 21, 21, 22, 22, 22]
    raw = sp.make_batch(seeds, 5, threads=2)
    qi, pi = (t.numpy() for t in data_mod.negative_pairs(raw))
    rooms = raw["pano_room"].reshape(-1)
    expected = {(i, p) for i in range(6) for p in range(6 * K)
                if p // K != i and seeds[p // K] == seeds[i] and rooms[p] >= 0
                and rooms[p] != raw["query_room"][i]}
    assert set(zip(qi.tolist(), pi.tolist())) == expected and len(qi) == len(expected)
    assert len(expected) > 0
    assert data_mod.negative_pairs(sp.make_batch(SEEDS, 5))[0].numel() == 0  # one query a home


def test_queries_per_home_batches():
    d = data_mod.DataConfig(queries_per_home=4)
    seeds = data_mod.OnlineBatches(d, 128, 8, seed=1).home_seeds(0)
    assert seeds[:4] == [seeds[0]] * 4 and seeds[4:] == [seeds[4]] * 4
    with pytest.raises(ValueError, match="queries_per_home"):
        data_mod.OnlineBatches(d, 128, 6, seed=1)


def test_home_max_rooms_widens_the_homes():
    default = [sp.Home(s).room_count for s in range(40, 52)]
    wide = [sp.Home(s, max_rooms=20).room_count for s in range(40, 52)]
    assert max(default) <= 12 and np.mean(wide) > np.mean(default) + 2
    b = sp.make_batch([40, 41], 1, home_max_rooms=20)
    assert b["query_rgb"].shape[0] == 2


def test_plain_finish_brightens_the_homes_and_reaches_the_sampler():
    # The same homes and poses, redrawn in the plain finish (white paint, light floors).
    opts = data_mod.sampler_options(data_mod.DataConfig(plain_finish_prob=1.0), 32, (32, 64))
    assert opts["plain_finish_prob"] == 1.0
    kw = dict(query_size=32, pano_height=32, pano_width=64)
    usual = sp.make_batch(SEEDS, 3, **kw)
    plain = sp.make_batch(SEEDS, 3, plain_finish_prob=1.0, **kw)
    np.testing.assert_array_equal(usual["pano_semantic"], plain["pano_semantic"])
    assert plain["query_rgb"].mean() > usual["query_rgb"].mean() + 10
    with pytest.raises(Exception, match="plain_finish_prob must lie in"):
        sp.make_batch(SEEDS, 3, plain_finish_prob=1.5, **kw)


@pytest.mark.parametrize("lever, brighter",
                         [("fill_light", 10), ("sun", 0), ("window_light", 0), ("glass_door", None)])
def test_photo_levers_change_the_photos_only_and_reach_the_sampler(lever, brighter):
    # The same poses and panoramas; only the photos get the extra light (the sun only where it
    # shines through a window), or glass doors (brighter None: they need not brighten).
    cfg = data_mod.DataConfig(**{f"{lever}_prob": 1.0, f"{lever}_max": 0.8})
    opts = data_mod.sampler_options(cfg, 32, (32, 64))
    assert opts[f"{lever}_prob"] == 1.0 and opts[f"{lever}_max"] == 0.8
    kw = dict(query_size=32, pano_height=32, pano_width=64)
    usual = sp.make_batch(SEEDS, 3, **kw)
    lit = sp.make_batch(SEEDS, 3, **{f"{lever}_prob": 1.0}, **kw)
    np.testing.assert_array_equal(usual["pano_semantic"], lit["pano_semantic"])
    np.testing.assert_array_equal(usual["query_position"], lit["query_position"])
    if brighter is None:
        assert not np.array_equal(lit["query_rgb"], usual["query_rgb"])
    else:
        assert lit["query_rgb"].mean() > usual["query_rgb"].mean() + brighter
    with pytest.raises(Exception, match=f"{lever}_prob must lie in"):
        sp.make_batch(SEEDS, 3, **{f"{lever}_prob": -0.5}, **kw)
