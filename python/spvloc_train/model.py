"""The SPVLoc network (the reference's `PerspectiveImageFromLayout`) in three configurations.

Module structure and parameter names are identical to the reference state_dict (official
section 2) in every configuration; only widths, depths and input sizes change (docs/networks.md).
The forward pieces are separately callable, as the parity contract (docs/parity.md) requires:
`encode_query`, `encode_pano`, `correlate`, `heads`, `mask`, `pose`, `layout`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Dict, Tuple

import torch
import torch.nn.functional as F
import torchvision
from torch import nn
from torchvision.models.resnet import BasicBlock

from .anchors import NUM_ANCHORS, decode_boxes, generate_anchors
from .losses import MultiLossCriterion


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Widths, depths and sizes of one network configuration (docs/networks.md)."""

    name: str
    query_size: int  # square query input, pixels
    query_backbone: str  # "efficientnet_v2_s" | "resnet18" | "resnet_mini"
    x1_channels: int  # stride-8 query feature
    x2_channels: int  # stride-32 query feature
    correlation_dim: int  # C: F, pano feature and correlation channels
    embedding_dim: int  # D: E, input of the layout decoder
    decoder_widths: Tuple[int, ...]  # layout decoder conv outputs; the heads use the last one
    pano_growth: int
    pano_blocks: Tuple[int, int, int, int]
    pano_init_features: int
    pano_bn_size: int
    r_dim: int  # r1/r2/r3 output channels
    r_star_dim: int  # R* channels
    mask_widths: Tuple[int, int, int, int, int]  # mask decoder blocks 1-5
    head_features: int  # classification / regression feature size
    compress_widths: Tuple[int, int, int]  # FeatureCompression conv1..conv3
    mlp_widths: Tuple[int, int, int]  # pose MLP fc1..fc3
    resnet_widths: Tuple[int, int, int, int] = (64, 128, 256, 512)
    resnet_blocks: Tuple[int, int, int, int] = (2, 2, 2, 2)
    pano_size: Tuple[int, int] = (128, 256)
    classes: int = 6
    size_extension_factor: float = 1.2
    correlation_size: int = 7  # query features are resized to this square size

    @property
    def pano_channels(self) -> int:
        """Channels after DenseNet's norm5 (input of c1)."""
        c = self.pano_init_features
        for i, n in enumerate(self.pano_blocks):
            c += n * self.pano_growth
            if i < 3:
                c //= 2
        return c

    @property
    def pano_feature_size(self) -> Tuple[int, int]:
        """Spatial size of the pano feature: stride 16 with a stride-1 transition3 pool."""
        h, w = self.pano_size
        return h // 16 - 1, w // 16 - 1

    @property
    def heads_size(self) -> Tuple[int, int]:
        """R* upsampled by the size extension factor (int() truncation as the reference)."""
        h, w = self.pano_feature_size
        return int(h * self.size_extension_factor), int(w * self.size_extension_factor)

    @property
    def pose_feature_dim(self) -> int:
        """Flattened FeatureCompression output: conv3 channels x two floor-mode 2x2 pools."""
        h, w = self.heads_size
        return self.compress_widths[2] * (h // 4) * (w // 4)


PAPER = ModelConfig(
    name="paper",
    query_size=256,
    query_backbone="efficientnet_v2_s",
    x1_channels=64,
    x2_channels=1280,
    correlation_dim=640,
    embedding_dim=256,
    decoder_widths=(128, 64, 32, 32),
    pano_growth=32,
    pano_blocks=(6, 12, 24, 16),
    pano_init_features=64,
    pano_bn_size=4,
    r_dim=256,
    r_star_dim=512,
    mask_widths=(256, 128, 64, 32, 16),
    head_features=256,
    compress_widths=(320, 160, 80),
    mlp_widths=(1280, 640, 128),
)

RESNET18 = dataclasses.replace(
    PAPER, name="resnet18", query_backbone="resnet18", x1_channels=128, x2_channels=512
)

MINI = ModelConfig(
    name="mini",
    query_size=128,
    query_backbone="resnet_mini",
    x1_channels=32,
    x2_channels=128,
    correlation_dim=64,
    embedding_dim=64,
    decoder_widths=(32, 16, 8, 8),
    pano_growth=16,
    pano_blocks=(2, 2, 2, 2),
    pano_init_features=32,
    pano_bn_size=2,
    r_dim=32,
    r_star_dim=64,
    mask_widths=(32, 16, 8, 8, 8),
    head_features=64,
    compress_widths=(48, 32, 16),
    mlp_widths=(256, 128, 64),
    resnet_widths=(16, 32, 64, 128),
    resnet_blocks=(1, 1, 1, 1),
)

#: The mini model with two residual blocks per query stage: the model issue's capacity lever,
#: grown from a mini file without changing its outputs (spvloc_train.grow).
MINI_DEEP = dataclasses.replace(MINI, name="mini-deep", resnet_blocks=(2, 2, 2, 2))

#: The mini model with a 128-channel correlation (F, panorama feature, correlation): the model
#: issue's width lever, grown from a mini file without changing its outputs (spvloc_train.grow).
MINI_WIDE = dataclasses.replace(MINI, name="mini-wide", correlation_dim=128)

#: The mini model on 256² queries (the paper's query size; its stride-32 feature is 8×8 instead
#: of 4×4): the model issue's query-size lever, started from a mini file's tensors unchanged
#: (spvloc_train.grow).
MINI_Q256 = dataclasses.replace(MINI, name="mini-q256", query_size=256)

CONFIGS: Dict[str, ModelConfig] = {
    c.name: c for c in (PAPER, RESNET18, MINI, MINI_DEEP, MINI_WIDE, MINI_Q256)}


def get_config(config: str) -> ModelConfig:
    """The named configuration; raises ValueError naming the valid ones."""
    if config not in CONFIGS:
        raise ValueError(f"unknown model config {config!r}; expected one of {sorted(CONFIGS)}")
    return CONFIGS[config]


# --------------------------------------------------------------------------------------------
# Query encoder


def _resnet_mini_children(widths, blocks) -> list:
    """torchvision ResNet layout (conv1, bn1, relu, maxpool, layer1..4) with BasicBlocks."""
    conv1 = nn.Conv2d(3, widths[0], kernel_size=7, stride=2, padding=3, bias=False)
    modules = [conv1, nn.BatchNorm2d(widths[0]), nn.ReLU(inplace=True)]
    modules.append(nn.MaxPool2d(kernel_size=3, stride=2, padding=1))
    inplanes = widths[0]
    for i, (planes, n) in enumerate(zip(widths, blocks)):
        stride = 1 if i == 0 else 2
        layer = []
        for b in range(n):
            downsample = None
            if b == 0 and (stride != 1 or inplanes != planes):
                downsample = nn.Sequential(
                    nn.Conv2d(inplanes, planes, 1, stride=stride, bias=False),
                    nn.BatchNorm2d(planes),
                )
            layer.append(BasicBlock(inplanes, planes, stride if b == 0 else 1, downsample))
            inplanes = planes
        modules.append(nn.Sequential(*layer))
    for m in nn.Sequential(*modules).modules():
        if isinstance(m, nn.Conv2d):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)
    return modules


class SpatialEmbeddingModule(nn.Module):
    """E = BN(ELU(conv1x1(x2))), not L2-normalised (the reference's `spatial` embedder)."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.embedding_conv = nn.Conv2d(in_channels, out_channels, 1)
        self.embedding_norm = nn.BatchNorm2d(out_channels)

    def forward(self, x):
        return self.embedding_norm(F.elu(self.embedding_conv(x)))


class ImageModule(nn.Module):
    """Query encoder: `layers_1` (stride 8, x1), `layers` (stride 32, x2), F and E."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.correlation_size = cfg.correlation_size
        if cfg.query_backbone == "efficientnet_v2_s":
            features = torchvision.models.efficientnet_v2_s(weights=None).features
            self.layers_1 = nn.Sequential(*[features[i] for i in range(4)])
            self.layers = nn.Sequential(*[features[i] for i in range(4, 8)])
        elif cfg.query_backbone == "resnet18":
            children = list(torchvision.models.resnet18(weights=None).children())
            self.layers_1 = nn.Sequential(*children[:6])
            self.layers = nn.Sequential(*children[6:8])
        elif cfg.query_backbone == "resnet_mini":
            children = _resnet_mini_children(cfg.resnet_widths, cfg.resnet_blocks)
            self.layers_1 = nn.Sequential(*children[:6])
            self.layers = nn.Sequential(*children[6:8])
        else:
            raise ValueError(f"unknown query backbone {cfg.query_backbone!r}")
        concat = cfg.x1_channels + cfg.x2_channels
        self.dim_adaption = (
            nn.Conv2d(concat, cfg.correlation_dim, 1) if concat != cfg.correlation_dim else None
        )
        self.embedding = SpatialEmbeddingModule(cfg.x2_channels, cfg.embedding_dim)

    def forward(self, img):
        """Returns (E, F, x1, x2)."""
        x1 = self.layers_1(img)
        x2 = self.layers(x1)
        size = (self.correlation_size, self.correlation_size)
        x2_small = F.interpolate(x2, size=size, mode="bilinear", align_corners=False)
        x1_small = F.interpolate(x1, size=size, mode="bilinear", align_corners=False)
        f = torch.cat([x2_small, x1_small], dim=1)
        if self.dim_adaption is not None:
            f = self.dim_adaption(f)
        return self.embedding(x2), f, x1, x2


class LayoutDecoder_V2(nn.Module):  # noqa: N801 - reference class name
    """Decodes E into per-pixel normals (tanh, 3) and semantic logits (classes): (B, 3+6, S, S)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        layers = []
        c = cfg.embedding_dim
        for w in cfg.decoder_widths:
            layers += [
                nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False),
                nn.Conv2d(c, w, 3, padding=1),
                nn.ReLU(inplace=True),
                nn.BatchNorm2d(w),
            ]
            c = w
        size = (cfg.query_size, cfg.query_size)
        layers.append(nn.Upsample(size=size, mode="bilinear", align_corners=False))
        self.decov_layers = nn.Sequential(*layers)
        self.semantic_head = nn.Sequential(
            nn.Conv2d(c, c, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.BatchNorm2d(c),
            nn.Conv2d(c, cfg.classes, 1),
        )
        self.layout_head = nn.Sequential(
            nn.Conv2d(c, c, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.BatchNorm2d(c),
            nn.Conv2d(c, 3, 1),
            nn.Tanh(),
        )

    def forward(self, e):
        x = self.decov_layers(e)
        return torch.cat([self.layout_head(x), self.semantic_head(x)], dim=1)


# --------------------------------------------------------------------------------------------
# Panorama encoder


class PanoFeatExtract(nn.Module):
    """Modified DenseNet on the 1-channel class-id panorama, then c1 (1x1) -> ELU -> n1 (BN).

    conv0 is a fresh biased 1-channel conv, transition3 pools 2x2 with stride 1 (7x15 output),
    and norm5 is used without a ReLU.
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        dense = torchvision.models.DenseNet(
            growth_rate=cfg.pano_growth,
            block_config=cfg.pano_blocks,
            num_init_features=cfg.pano_init_features,
            bn_size=cfg.pano_bn_size,
        ).features
        dense.transition3.pool = nn.AvgPool2d(kernel_size=2, stride=1)
        conv0 = nn.Conv2d(1, cfg.pano_init_features, 7, stride=2, padding=3, bias=True)
        self.backdense_0 = nn.Sequential(conv0)
        self.backdense_1 = nn.Sequential(*list(dense.children())[1:])
        self.c1 = nn.Conv2d(cfg.pano_channels, cfg.correlation_dim, 1)
        self.n1 = nn.BatchNorm2d(cfg.correlation_dim)

    def forward(self, pano):
        x = self.backdense_1(self.backdense_0(pano))
        return self.n1(F.elu(self.c1(x)))


# --------------------------------------------------------------------------------------------
# Correlation, mask decoder, heads


class ConvBlock(nn.Module):
    """conv (bias) -> ELU -> BN, then an optional nearest upsample (SPVLoc's own block)."""

    def __init__(self, cin, cout, kernel_size=3, stride=1, padding=1, upsampling_factor=None):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, kernel_size, stride=stride, padding=padding)
        self.bn = nn.BatchNorm2d(cout)
        self.upsampling_factor = upsampling_factor

    def forward(self, x):
        x = self.bn(F.elu(self.conv(x)))
        if self.upsampling_factor is not None:
            x = F.interpolate(x, scale_factor=self.upsampling_factor, mode="nearest")
        return x


class ViewportDecoder(nn.Module):
    """Viewport-mask decoder on the pre-resize R*: (P, 1, H_pano, W_pano) logits."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        w = cfg.mask_widths
        self.pano_size = cfg.pano_size
        self.block1 = ConvBlock(cfg.r_star_dim, w[0], upsampling_factor=2)
        self.block2 = ConvBlock(w[0], w[1], upsampling_factor=2)
        self.block3 = ConvBlock(w[1], w[2], upsampling_factor=2)
        self.block4 = ConvBlock(w[2], w[3])
        self.block5 = ConvBlock(w[3], w[4])
        self.seg_out = nn.Conv2d(w[4], 1, 3, padding=1)
        nn.init.zeros_(self.seg_out.weight)
        nn.init.constant_(self.seg_out.bias, -math.log(0.99 / 0.01))

    def forward(self, r_star):
        x = self.block4(self.block3(self.block2(self.block1(r_star))))
        x = F.interpolate(x, size=tuple(self.pano_size), mode="nearest")
        return self.seg_out(self.block5(x))


def depthwise_correlation(x: torch.Tensor, kernel: torch.Tensor) -> torch.Tensor:
    """Per-sample depth-wise cross-correlation (no flip), zero pad 1: (P,C,H,W) * (P,C,3,3)."""
    p, c, h, w = x.shape
    out = F.conv2d(x.reshape(1, p * c, h, w), kernel.reshape(p * c, 1, *kernel.shape[2:]),
                   padding=kernel.shape[-1] // 2, groups=p * c)  # fmt: skip
    return out.reshape(p, c, h, w)


class CorrelationModel(nn.Module):
    """Correlates the query feature F with pano features and builds R* (official section 1.3)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        c, r = cfg.correlation_dim, cfg.r_dim
        self.size_extension_factor = cfg.size_extension_factor
        self.f_conv1 = ConvBlock(c, c, padding=0)
        self.f_conv2 = ConvBlock(c, c, padding=0)
        self.r1_conv = ConvBlock(c, r)
        self.r2_conv = ConvBlock(c, r)
        self.r3_conv = ConvBlock(c, r)
        self.r_star_conv = ConvBlock(3 * r, cfg.r_star_dim)
        self.mask_decoder = ViewportDecoder(cfg)

    def forward(self, f, pano_feat) -> Dict[str, torch.Tensor]:
        """f (1 or P, C, 7, 7) paired with pano_feat (P, C, h, w); a batch of 1 is broadcast."""
        f_hat = self.f_conv2(self.f_conv1(f))
        f_tilde = f.mean(dim=(2, 3), keepdim=True)
        p = pano_feat.shape[0]
        if f.shape[0] != p:
            if f.shape[0] != 1:
                raise ValueError(f"F batch {f.shape[0]} does not pair with {p} pano features")
            f_hat_p, f_tilde_p = f_hat.expand(p, -1, -1, -1), f_tilde.expand(p, -1, -1, -1)
        else:
            f_hat_p, f_tilde_p = f_hat, f_tilde
        corr = depthwise_correlation(pano_feat, f_hat_p)
        r1 = self.r1_conv(corr)
        r2 = self.r2_conv(pano_feat * f_tilde_p)
        r3 = self.r3_conv(pano_feat - f_tilde_p)
        r_star = self.r_star_conv(torch.cat([r2, r3, r1], dim=1))
        h, w = r_star.shape[2:]
        size = (int(h * self.size_extension_factor), int(w * self.size_extension_factor))
        r_star_up = F.interpolate(r_star, size=size, mode="bilinear", align_corners=False)
        return dict(f_hat=f_hat, f_tilde=f_tilde, corr=corr, r_star=r_star, r_star_up=r_star_up)


class _HeadTrunk(nn.Module):
    """Four 3x3 convs with ELU (RetinaNet head trunk) and a 3x3 output conv."""

    def __init__(self, cin: int, feature_size: int, out_channels: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, feature_size, 3, padding=1)
        self.conv2 = nn.Conv2d(feature_size, feature_size, 3, padding=1)
        self.conv3 = nn.Conv2d(feature_size, feature_size, 3, padding=1)
        self.conv4 = nn.Conv2d(feature_size, feature_size, 3, padding=1)
        self.output = nn.Conv2d(feature_size, out_channels, 3, padding=1)
        nn.init.zeros_(self.output.weight)

    def trunk(self, x):
        for conv in (self.conv1, self.conv2, self.conv3, self.conv4):
            x = F.elu(conv(x))
        return self.output(x)


class ClassificationModel(_HeadTrunk):
    """(P, C, 8, 18) -> sigmoid class probabilities (P, 8*18*35, 2), channel = a*2 + class."""

    def __init__(self, cin, num_anchors=NUM_ANCHORS, num_classes=2, feature_size=256):
        super().__init__(cin, feature_size, num_anchors * num_classes)
        self.num_classes = num_classes
        nn.init.constant_(self.output.bias, -math.log((1.0 - 0.01) / 0.01))

    def logits(self, x):
        """The class logits (P, 8*18*35, 2) before the sigmoid (what the training loss uses)."""
        out = self.trunk(x).permute(0, 2, 3, 1)
        return out.reshape(out.shape[0], -1, self.num_classes)

    def forward(self, x):
        return torch.sigmoid(self.logits(x))


class RegressionModel(_HeadTrunk):
    """(P, C, 8, 18) -> raw box deltas (P, 8*18*35, 4), channel = a*4 + (dx, dy, dw, dh)."""

    def __init__(self, cin, num_anchors=NUM_ANCHORS, feature_size=256):
        super().__init__(cin, feature_size, num_anchors * 4)
        nn.init.zeros_(self.output.bias)

    def forward(self, x):
        out = self.trunk(x).permute(0, 2, 3, 1)
        return out.reshape(out.shape[0], -1, 4)


class BoundingBoxDecoder(nn.Module):
    """Correlation model plus the RetinaNet-like classification and regression heads."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.correlation_model = CorrelationModel(cfg)
        self.classification = ClassificationModel(cfg.r_star_dim, feature_size=cfg.head_features)
        self.regression = RegressionModel(cfg.r_star_dim, feature_size=cfg.head_features)


# --------------------------------------------------------------------------------------------
# Pose branch


class FeatureCompression(nn.Module):
    """conv1 -> maxpool 2 -> ELU -> conv2 -> maxpool 2 -> ELU -> conv3 -> ELU -> flatten (C,H,W)."""

    def __init__(self, cin: int, c1: int, c2: int, c3: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, c1, 3, padding=1)
        self.conv2 = nn.Conv2d(c1, c2, 3, padding=1)
        self.conv3 = nn.Conv2d(c2, c3, 3, padding=1)

    def forward(self, x):
        x = F.elu(F.max_pool2d(self.conv1(x), 2))
        x = F.elu(F.max_pool2d(self.conv2(x), 2))
        return torch.flatten(F.elu(self.conv3(x)), 1)


class PoseEstimatorMLP(nn.Module):
    """fc1 -> ReLU -> fc2 -> ReLU -> fc3 -> ReLU -> (fc4_1: delta_t, fc4_2: log-quaternion)."""

    def __init__(self, cin: int, widths: Tuple[int, int, int]):
        super().__init__()
        self.fc1 = nn.Linear(cin, widths[0])
        self.fc2 = nn.Linear(widths[0], widths[1])
        self.fc3 = nn.Linear(widths[1], widths[2])
        self.fc4_1 = nn.Linear(widths[2], 3)
        self.fc4_2 = nn.Linear(widths[2], 3)

    def forward(self, x):
        x = F.relu(self.fc3(F.relu(self.fc2(F.relu(self.fc1(x))))))
        return self.fc4_1(x), self.fc4_2(x)


# --------------------------------------------------------------------------------------------
# The network


class PerspectiveImageFromLayout(nn.Module):
    """The SPVLoc network; registration order = the reference state-dict order."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.config = cfg
        self.query_embedder = ImageModule(cfg)
        self.layout_decoder = LayoutDecoder_V2(cfg)
        self.panorama_embedder = PanoFeatExtract(cfg)
        self.bounding_box_decoder = BoundingBoxDecoder(cfg)
        self.pano_bb_compress = FeatureCompression(cfg.r_star_dim, *cfg.compress_widths)
        self.pose_estimator_mlp = PoseEstimatorMLP(cfg.pose_feature_dim, cfg.mlp_widths)
        self.gnn_loss = MultiLossCriterion()
        # Anchors are not in the state dict (the reference computes them on the fly).
        self.register_buffer("anchors", generate_anchors(*cfg.heads_size), persistent=False)

    # -- pieces ---------------------------------------------------------------------------

    def encode_query(self, img):
        """img (B, 3, S, S), ImageNet-normalised RGB -> (E, F, x1, x2)."""
        return self.query_embedder(img)

    def layout(self, e):
        """E -> (B, 9, S, S): normals (tanh, 3) then semantic logits (6)."""
        return self.layout_decoder(e)

    def encode_pano(self, pano):
        """pano (P, 1, 128, 256) class ids 0..5 as float -> pano feature (P, C, 7, 15)."""
        return self.panorama_embedder(pano)

    def correlate(self, f, pano_feat):
        """dict(f_hat, f_tilde, corr, r_star, r_star_up); F of batch 1 is shared by all panos."""
        return self.bounding_box_decoder.correlation_model(f, pano_feat)

    def heads(self, r_star_up):
        """R*↑ -> (class probabilities (P, 5040, 2) after sigmoid, raw deltas (P, 5040, 4))."""
        bbd = self.bounding_box_decoder
        return bbd.classification(r_star_up), bbd.regression(r_star_up)

    def mask(self, r_star):
        """Pre-resize R* -> viewport mask logits (P, 1, 128, 256)."""
        return self.bounding_box_decoder.correlation_model.mask_decoder(r_star)

    def pose(self, r_star_up, fov):
        """R*↑ and the full horizontal FoV in radians ((), (1,) or (P,)) ->
        (pose_feat, pose_in, delta_t, log_q); pose_in = L2-normalise(pose_feat) * fov."""
        pose_feat = self.pano_bb_compress(r_star_up)
        fov = torch.as_tensor(fov, dtype=pose_feat.dtype, device=pose_feat.device)
        pose_in = F.normalize(pose_feat, p=2, dim=-1, eps=1e-12) * fov.reshape(-1, 1)
        delta_t, log_q = self.pose_estimator_mlp(pose_in)
        return pose_feat, pose_in, delta_t, log_q

    def decode_boxes(self, reg):
        """Raw deltas (P, N, 4) -> boxes (x1, y1, x2, y2) in pano pixels on the model's anchors."""
        return decode_boxes(self.anchors, reg)

    @staticmethod
    def score(cls_prob):
        """Retrieval score per pano: max over anchors of the class-1 probability, (P,)."""
        return cls_prob[..., 1].max(dim=-1).values

    # -- training forward -----------------------------------------------------------------

    def forward(self, query, pano, fov, pano_query_index=None, negative_pairs=None,
                mask_index=None):
        """Everything the losses need, for B queries and P panoramas.

        query (B, 3, S, S); pano (P, 1, 128, 256); fov (B,) radians, per query;
        pano_query_index (P,) long, the query each pano is paired with (default: all query 0
        when B == 1, else pano i with query i). Returns a dict with layout (B, 9, S, S),
        cls (P, N, 2), cls_logits (P, N, 2), reg (P, N, 4), mask (P, 1, 128, 256), score (P,),
        delta_t (P, 3), log_q (P, 3). `negative_pairs` (query index (M,), pano index (M,))
        adds neg_cls_logits (M, N, 2): the class logits of extra pairs of a query with a pano
        of another room (the trainer's wrong-room negatives; no box, mask or pose for them).
        `mask_index` (Q,) long runs the viewport decoder on those pairs only (mask (Q, 1, ...)).
        """
        e, f, _, _ = self.encode_query(query)
        if pano_query_index is None:
            n = query.shape[0]
            pano_query_index = torch.zeros(pano.shape[0], dtype=torch.long, device=pano.device)
            if n != 1:
                pano_query_index = torch.arange(pano.shape[0], device=pano.device)
        fov = torch.as_tensor(fov, dtype=query.dtype, device=query.device).reshape(-1)
        pano_feat = self.encode_pano(pano)
        p = pano_feat.shape[0]
        query_index, paired = pano_query_index, pano_feat
        if negative_pairs is not None:
            # One correlation batch for all pairs: its BatchNorms then normalise and track the
            # statistics of the whole mix, as they are used at test time. (Two calls would give
            # the negatives their own batch statistics and running stats the test never sees.)
            query_index = torch.cat([query_index, negative_pairs[0]])
            paired = torch.cat([paired, pano_feat[negative_pairs[1]]])
        corr = self.correlate(f[query_index], paired)
        r_star, r_star_up = corr["r_star"][:p], corr["r_star_up"]
        bbd = self.bounding_box_decoder
        all_logits = bbd.classification.logits(r_star_up)
        cls_logits, r_star_up = all_logits[:p], r_star_up[:p]
        cls, reg = torch.sigmoid(cls_logits), bbd.regression(r_star_up)
        fov_p = fov[pano_query_index] if fov.numel() > 1 else fov
        _, _, delta_t, log_q = self.pose(r_star_up, fov_p)
        extra = {}
        if negative_pairs is not None:
            extra["neg_cls_logits"] = all_logits[p:]
        return dict(
            **extra,
            layout=self.layout(e),
            cls=cls,
            cls_logits=cls_logits,
            reg=reg,
            mask=self.mask(r_star if mask_index is None else r_star[mask_index]),
            score=self.score(cls),
            delta_t=delta_t,
            log_q=log_q,
        )


def build_model(config: str) -> PerspectiveImageFromLayout:
    """The network of the named configuration (a key of CONFIGS), default init."""
    return PerspectiveImageFromLayout(get_config(config))


def count_learnable(model: nn.Module) -> int:
    """Learnable parameter count (the reference header's 56,462,316 for paper)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


__all__ = [
    "ModelConfig",
    "CONFIGS",
    "get_config",
    "build_model",
    "count_learnable",
    "PerspectiveImageFromLayout",
    "depthwise_correlation",
]
