"""Structure, names, counts and stage shapes of the three network configurations."""

import math

import pytest
import torch
import torch.nn.functional as F

from spvloc_train.anchors import base_anchors, decode_boxes, generate_anchors
from spvloc_train.model import CONFIGS, build_model, count_learnable, depthwise_correlation
from spvloc_train.pose import (
    decode_pose,
    matrix_to_quaternion,
    quaternion_exp,
    quaternion_log,
    quaternion_to_matrix,
)


@pytest.fixture(scope="module")
def paper():
    torch.manual_seed(0)
    return build_model("paper").eval()


@pytest.fixture(scope="module")
def mini():
    torch.manual_seed(0)
    return build_model("mini").eval()


def test_paper_counts_match_reference_header(paper):
    sd = paper.state_dict()
    assert len(sd) == 1693
    assert count_learnable(paper) == 56_462_316
    assert sum(v.numel() for k, v in sd.items() if "running_" in k) == 246_064


def test_paper_submodule_counts_match_reference_table(paper):
    def n(prefix):
        return sum(p.numel() for k, p in paper.named_parameters() if k.startswith(prefix))

    corr = "bounding_box_decoder.correlation_model."
    assert n("query_embedder.") == 21_366_736
    assert n("query_embedder.embedding.") == 328_448
    assert n("query_embedder.dim_adaption.") == 860_800
    assert n("panorama_embedder.") == 7_604_928
    assert n(corr) - n(corr + "mask_decoder.") == 15_343_104
    assert n(corr + "mask_decoder.") == 1_572_961
    assert n("bounding_box_decoder.classification.") == 3_111_494
    assert n("bounding_box_decoder.regression.") == 3_272_844
    assert n("pano_bb_compress.") == 2_051_120
    assert n("pose_estimator_mlp.") == 1_723_142
    assert n("layout_decoder.") == 415_977
    assert n("gnn_loss.") == 10


REFERENCE_SHAPES = {
    "query_embedder.layers_1.0.0.weight": (24, 3, 3, 3),
    "query_embedder.layers_1.1.1.block.0.0.weight": (24, 24, 3, 3),
    "query_embedder.layers_1.3.3.block.1.0.weight": (64, 256, 1, 1),
    "query_embedder.layers.0.0.block.2.fc1.weight": (16, 256, 1, 1),
    "query_embedder.layers.3.0.weight": (1280, 256, 1, 1),
    "query_embedder.layers.3.1.running_var": (1280,),
    "query_embedder.dim_adaption.weight": (640, 1344, 1, 1),
    "query_embedder.embedding.embedding_conv.weight": (256, 1280, 1, 1),
    "query_embedder.embedding.embedding_norm.running_mean": (256,),
    "layout_decoder.decov_layers.1.weight": (128, 256, 3, 3),
    "layout_decoder.decov_layers.15.weight": (32,),
    "layout_decoder.semantic_head.3.weight": (6, 32, 1, 1),
    "layout_decoder.layout_head.2.bias": (32,),
    "panorama_embedder.backdense_0.0.weight": (64, 1, 7, 7),
    "panorama_embedder.backdense_0.0.bias": (64,),
    "panorama_embedder.backdense_1.0.weight": (64,),
    "panorama_embedder.backdense_1.3.denselayer6.conv1.weight": (128, 224, 1, 1),
    "panorama_embedder.backdense_1.9.denselayer16.conv2.weight": (32, 128, 3, 3),
    "panorama_embedder.backdense_1.8.conv.weight": (512, 1024, 1, 1),
    "panorama_embedder.backdense_1.10.running_var": (1024,),
    "panorama_embedder.c1.weight": (640, 1024, 1, 1),
    "panorama_embedder.n1.weight": (640,),
    "bounding_box_decoder.correlation_model.f_conv2.conv.weight": (640, 640, 3, 3),
    "bounding_box_decoder.correlation_model.r3_conv.bn.running_mean": (256,),
    "bounding_box_decoder.correlation_model.r_star_conv.conv.weight": (512, 768, 3, 3),
    "bounding_box_decoder.correlation_model.mask_decoder.block5.conv.weight": (16, 32, 3, 3),
    "bounding_box_decoder.correlation_model.mask_decoder.seg_out.weight": (1, 16, 3, 3),
    "bounding_box_decoder.classification.conv1.weight": (256, 512, 3, 3),
    "bounding_box_decoder.classification.output.weight": (70, 256, 3, 3),
    "bounding_box_decoder.regression.output.weight": (140, 256, 3, 3),
    "pano_bb_compress.conv1.weight": (320, 512, 3, 3),
    "pose_estimator_mlp.fc1.weight": (1280, 640),
    "pose_estimator_mlp.fc4_2.weight": (3, 128),
    "gnn_loss.sa_decode_semantics": (1,),
}


def test_paper_reference_key_shapes(paper):
    sd = paper.state_dict()
    for key, shape in REFERENCE_SHAPES.items():
        assert tuple(sd[key].shape) == shape, key
    names = [k.split(".")[0] for k in sd]
    order = list(dict.fromkeys(names))
    assert order == [
        "query_embedder",
        "layout_decoder",
        "panorama_embedder",
        "bounding_box_decoder",
        "pano_bb_compress",
        "pose_estimator_mlp",
        "gnn_loss",
    ]


def test_reference_modifications(paper):
    pe = paper.panorama_embedder
    assert pe.backdense_0[0].bias is not None
    pool = pe.backdense_1[8].pool
    assert isinstance(pool, torch.nn.AvgPool2d) and pool.stride == 1 and pool.kernel_size == 2
    assert isinstance(pe.backdense_1[10], torch.nn.BatchNorm2d)
    assert len(pe.backdense_1) == 11
    eff_bn = paper.query_embedder.layers_1[0][1]
    assert eff_bn.eps == pytest.approx(1e-3)
    heads = paper.bounding_box_decoder
    assert torch.count_nonzero(heads.classification.output.weight) == 0
    assert heads.classification.output.bias[0].item() == pytest.approx(-math.log(99.0))
    assert torch.count_nonzero(heads.regression.output.bias) == 0
    seg = heads.correlation_model.mask_decoder.seg_out
    assert seg.bias.item() == pytest.approx(-math.log(99.0))


def test_resnet18_structure():
    m = build_model("resnet18")
    sd = m.state_dict()
    assert m.query_embedder.dim_adaption is None
    assert not any(k.startswith("query_embedder.dim_adaption") for k in sd)
    assert tuple(sd["query_embedder.layers_1.0.weight"].shape) == (64, 3, 7, 7)
    assert tuple(sd["query_embedder.layers_1.5.1.conv2.weight"].shape) == (128, 128, 3, 3)
    assert tuple(sd["query_embedder.layers.1.0.downsample.0.weight"].shape) == (512, 256, 1, 1)
    assert tuple(sd["query_embedder.embedding.embedding_conv.weight"].shape) == (256, 512, 1, 1)


def test_mini_structure(mini):
    sd = mini.state_dict()
    assert tuple(sd["query_embedder.layers_1.0.weight"].shape) == (16, 3, 7, 7)
    assert tuple(sd["query_embedder.layers_1.4.0.conv1.weight"].shape) == (16, 16, 3, 3)
    assert tuple(sd["query_embedder.layers_1.5.0.downsample.0.weight"].shape) == (32, 16, 1, 1)
    assert tuple(sd["query_embedder.layers.1.0.conv2.weight"].shape) == (128, 128, 3, 3)
    assert tuple(sd["query_embedder.dim_adaption.weight"].shape) == (64, 160, 1, 1)
    assert tuple(sd["panorama_embedder.backdense_1.9.denselayer2.conv1.weight"].shape) == (
        32,
        48,
        1,
        1,
    )
    assert tuple(sd["panorama_embedder.backdense_1.10.weight"].shape) == (64,)
    assert tuple(sd["pano_bb_compress.conv3.weight"].shape) == (16, 32, 3, 3)
    assert tuple(sd["pose_estimator_mlp.fc1.weight"].shape) == (256, 128)
    assert tuple(sd["bounding_box_decoder.correlation_model.mask_decoder.seg_out.weight"].shape) == (
        1,
        8,
        3,
        3,
    )


@pytest.mark.parametrize("name", ["mini", "resnet18", "paper"])
def test_stage_shapes(name, request):
    cfg = CONFIGS[name]
    model = request.getfixturevalue(name) if name != "resnet18" else build_model(name).eval()
    s, c = cfg.query_size, cfg.correlation_dim
    with torch.no_grad():
        e, f, x1, x2 = model.encode_query(torch.randn(1, 3, s, s))
        assert x1.shape == (1, cfg.x1_channels, s // 8, s // 8)
        assert x2.shape == (1, cfg.x2_channels, s // 32, s // 32)
        assert e.shape == (1, cfg.embedding_dim, s // 32, s // 32)
        assert f.shape == (1, c, 7, 7)
        assert model.layout(e).shape == (1, 9, s, s)
        pano = torch.randint(0, 6, (2, 1, 128, 256)).float()
        feat = model.encode_pano(pano)
        assert feat.shape == (2, c, 7, 15)
        d = model.correlate(f, feat)
        assert d["f_hat"].shape == (1, c, 3, 3)
        assert d["f_tilde"].shape == (1, c, 1, 1)
        assert d["corr"].shape == (2, c, 7, 15)
        assert d["r_star"].shape == (2, cfg.r_star_dim, 7, 15)
        assert d["r_star_up"].shape == (2, cfg.r_star_dim, 8, 18)
        cls, reg = model.heads(d["r_star_up"])
        assert cls.shape == (2, 5040, 2) and reg.shape == (2, 5040, 4)
        assert model.mask(d["r_star"]).shape == (2, 1, 128, 256)
        pose_feat, pose_in, dt, lq = model.pose(d["r_star_up"], torch.tensor([1.2]))
        assert pose_feat.shape == (2, cfg.pose_feature_dim) and pose_in.shape == pose_feat.shape
        assert dt.shape == (2, 3) and lq.shape == (2, 3)


def test_correlation_pieces_follow_the_reference_graph(mini):
    torch.manual_seed(1)
    cm = mini.bounding_box_decoder.correlation_model
    f = torch.randn(1, 64, 7, 7)
    pano = torch.randn(3, 64, 7, 15)
    with torch.no_grad():
        d = mini.correlate(f, pano)
        f_hat = cm.f_conv2(cm.f_conv1(f))
        torch.testing.assert_close(d["f_hat"], f_hat)
        torch.testing.assert_close(d["f_tilde"], F.avg_pool2d(f, 7))
        for p in range(3):  # plain cross-correlation of channel c with kernel c, no flip
            for ch in (0, 17, 63):
                ref = F.conv2d(pano[p : p + 1, ch : ch + 1], f_hat[:, ch : ch + 1], padding=1)
                torch.testing.assert_close(d["corr"][p, ch], ref[0, 0], rtol=1e-5, atol=1e-5)
        r = torch.cat([cm.r2_conv(pano * d["f_tilde"]), cm.r3_conv(pano - d["f_tilde"]),
                       cm.r1_conv(d["corr"])], 1)  # fmt: skip
        torch.testing.assert_close(d["r_star"], cm.r_star_conv(r))
        up = F.interpolate(d["r_star"], size=(8, 18), mode="bilinear", align_corners=False)
        torch.testing.assert_close(d["r_star_up"], up)
        # F with the pano batch gives the same as the broadcast single query.
        d2 = mini.correlate(f.expand(3, -1, -1, -1), pano)
        torch.testing.assert_close(d2["r_star_up"], d["r_star_up"])


def test_depthwise_correlation_matches_loop():
    torch.manual_seed(2)
    x, k = torch.randn(2, 4, 5, 6), torch.randn(2, 4, 3, 3)
    out = depthwise_correlation(x, k)
    xp = F.pad(x, (1, 1, 1, 1))
    ref = torch.zeros_like(x)
    for i in range(5):
        for j in range(6):
            ref[:, :, i, j] = (xp[:, :, i : i + 3, j : j + 3] * k).sum(dim=(2, 3))
    torch.testing.assert_close(out, ref, rtol=1e-5, atol=1e-5)


def test_heads_channel_layout(mini):
    torch.manual_seed(3)
    r = torch.randn(1, 64, 8, 18)
    cls_head = mini.bounding_box_decoder.classification
    with torch.no_grad():
        cls_head.output.weight.normal_(0, 0.01)
        cls, _ = mini.heads(r)
        raw = torch.sigmoid(cls_head.trunk(r))  # (1, 70, 8, 18)
        y, x, a, k = 3, 11, 20, 1
        assert cls[0, (y * 18 + x) * 35 + a, k] == raw[0, a * 2 + k, y, x]
        assert mini.score(cls)[0] == cls[0, :, 1].max()
        cls_head.output.weight.zero_()


def test_anchors_match_reference_examples():
    base = base_anchors()
    wh = base[:, 2:] - base[:, :2]
    for a, (w, h) in {0: (31.6, 12.6), 6: (221.4, 88.5), 21: (20, 20), 27: (140, 140),
                      34: (127.8, 153.4)}.items():  # fmt: skip
        assert wh[a, 0] == pytest.approx(w, abs=0.06) and wh[a, 1] == pytest.approx(h, abs=0.06)
    anchors = generate_anchors(8, 18)
    assert anchors.shape == (5040, 4)
    centres = 0.5 * (anchors[:, :2] + anchors[:, 2:])
    assert centres[:, 0].min().item() == pytest.approx(8, abs=1e-4)
    assert centres[:, 0].max().item() == pytest.approx(280, abs=1e-4)
    assert centres[:, 1].min().item() == pytest.approx(8, abs=1e-4)
    assert centres[:, 1].max().item() == pytest.approx(120, abs=1e-4)
    n = (2 * 18 + 5) * 35 + 9  # y = 2, x = 5, anchor 9
    torch.testing.assert_close(centres[n], torch.tensor([5.5 * 16, 2.5 * 16]))
    torch.testing.assert_close(anchors[n] - anchors[n].new_tensor([88, 40, 88, 40]),
                               torch.from_numpy(base[9]).float())  # fmt: skip


def test_box_decoding():
    anchors = torch.tensor([[0.0, 0.0, 20.0, 10.0]])
    assert torch.equal(decode_boxes(anchors, torch.zeros(1, 1, 4))[0], anchors)
    out = decode_boxes(anchors, torch.tensor([[[1.0, -2.0, math.log(2) / 0.2, 0.0]]]))[0, 0]
    # cx = 10 + 0.1*1*20 = 12, cy = 5 - 0.1*2*10 = 3, w = 40, h = 10
    torch.testing.assert_close(out, torch.tensor([-8.0, -2.0, 32.0, 8.0]))


def test_fov_conditioning(mini):
    torch.manual_seed(4)
    r = torch.randn(2, 64, 8, 18)
    with torch.no_grad():
        feat, pin, dt, lq = mini.pose(r, torch.tensor([0.9, 1.5]))
        torch.testing.assert_close(pin.norm(dim=1), torch.tensor([0.9, 1.5]))
        torch.testing.assert_close(pin / pin.norm(dim=1, keepdim=True),
                                   feat / feat.norm(dim=1, keepdim=True))  # fmt: skip
        dt2, lq2 = mini.pose_estimator_mlp(pin)
        torch.testing.assert_close(dt, dt2)
        torch.testing.assert_close(lq, lq2)


def test_training_forward_pairs_queries_and_panos(mini):
    torch.manual_seed(5)
    q = torch.randn(2, 3, 128, 128)
    pano = torch.randint(0, 6, (3, 1, 128, 256)).float()
    idx = torch.tensor([0, 1, 1])
    with torch.no_grad():
        out = mini(q, pano, torch.tensor([1.0, 1.3]), idx)
        _, f, _, _ = mini.encode_query(q[1:2])
        d = mini.correlate(f, mini.encode_pano(pano[2:3]))
        _, _, dt, _ = mini.pose(d["r_star_up"], 1.3)
    assert out["layout"].shape == (2, 9, 128, 128)
    assert out["mask"].shape == (3, 1, 128, 256)
    torch.testing.assert_close(out["delta_t"][2:3], dt, rtol=1e-4, atol=1e-5)


def test_quaternion_maps_roundtrip():
    torch.manual_seed(6)
    q = F.normalize(torch.randn(50, 4), dim=1)
    q = torch.where(q[:, :1] < 0, -q, q)
    torch.testing.assert_close(quaternion_exp(quaternion_log(q)), q, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(quaternion_log(-q), quaternion_log(q))
    torch.testing.assert_close(matrix_to_quaternion(quaternion_to_matrix(q)), q, rtol=1e-5, atol=1e-5)
    r = quaternion_to_matrix(q)
    torch.testing.assert_close(r @ r.transpose(1, 2), torch.eye(3).expand(50, 3, 3), atol=1e-5, rtol=0)
    # a quarter turn about z: q = (cos 45deg, 0, 0, sin 45deg); log = (0, 0, pi/4)
    qz = torch.tensor([math.sqrt(0.5), 0, 0, math.sqrt(0.5)])
    torch.testing.assert_close(quaternion_log(qz), torch.tensor([0, 0, math.pi / 4]))
    torch.testing.assert_close(quaternion_to_matrix(qz) @ torch.tensor([1.0, 0, 0]),
                               torch.tensor([0.0, 1, 0]), atol=1e-6, rtol=0)  # fmt: skip
    assert torch.equal(quaternion_log(torch.tensor([1.0, 0, 0, 0])), torch.zeros(3))
    half_turns = torch.tensor([[0.0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0.6, 0.8, 0]])
    q_back = matrix_to_quaternion(quaternion_to_matrix(half_turns))
    torch.testing.assert_close(q_back, half_turns, atol=1e-6, rtol=0)
    pos, qq = decode_pose(torch.tensor([1.0, 2, 3]), torch.tensor([0.5, 0, -1]), torch.zeros(3))
    assert pos.tolist() == [1.5, 2, 2] and qq.tolist() == [1, 0, 0, 0]


def test_negative_pairs_match_the_paired_forward():
    # An extra (query, pano) pair gives the class logits of that pano paired with that query.
    torch.manual_seed(0)
    model = build_model("mini").eval()
    q = torch.randn(2, 3, 128, 128)
    pano = torch.randint(0, 6, (3, 1, 128, 256)).float()
    with torch.no_grad():
        out = model(q, pano, torch.tensor([1.0, 1.4]), torch.tensor([0, 0, 1]),
                    negative_pairs=(torch.tensor([1, 0]), torch.tensor([0, 2])))
        direct = model(q, pano, torch.tensor([1.0, 1.4]), torch.tensor([1, 0, 0]))
    torch.testing.assert_close(out["neg_cls_logits"][0], direct["cls_logits"][0])
    torch.testing.assert_close(out["neg_cls_logits"][1], direct["cls_logits"][2])


def test_negative_pairs_share_one_batchnorm_batch():
    # In training the negatives go through the correlation BatchNorms in the same batch as the
    # reference pairs: the running statistics are updated once per forward, from the whole mix.
    torch.manual_seed(0)
    model = build_model("mini").train()
    bn = model.bounding_box_decoder.correlation_model.r_star_conv.bn
    q = torch.randn(2, 3, 128, 128)
    pano = torch.randint(0, 6, (3, 1, 128, 256)).float()
    model(q, pano, torch.tensor([1.0, 1.4]), torch.tensor([0, 0, 1]),
          negative_pairs=(torch.tensor([1, 0]), torch.tensor([0, 2])))
    assert int(bn.num_batches_tracked) == 1
