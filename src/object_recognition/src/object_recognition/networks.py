"""The recogniser's networks, written by hand in the state-dict key layout of their reference implementations
(torchvision's MobileNetV2 and GoogLeNet, the lukemelas port's EfficientNet-Lite0), so that those weights files load
strictly. Each module's forward gives (pooled features, ImageNet logits or None without the classifier head).

EfficientNet-Lite0 computes TensorFlow's "SAME" padding from its input, so any input size works; the
efficientnet-lite-pytorch package is not used: its model is built for one image size and its loader downloads
weights. torch is imported on first use: a backbone loaded from a cached ONNX export runs without it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

NUM_CLASSES = 1000
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True)
class Network:
    """A network class and the keys its weights files hold beyond the features."""

    module: type  # module(head: bool) -> an nn.Module in the reference key layout
    head_keys: tuple[str, ...]  # the ImageNet classifier's keys: a file without them gives a module without head
    ignore_prefixes: tuple[str, ...] = ()  # keys of the reference layout not used here (GoogLeNet's aux classifiers)


@lru_cache(maxsize=1)
def _networks() -> dict[str, Network]:
    """The network classes, built on first use so that importing this module needs no torch."""
    import torch
    from torch import nn
    from torch.nn import functional as F

    class ConvBNAct(nn.Sequential):
        """torchvision's Conv2dNormActivation: keys .0 (conv, no bias), .1 (batch norm); ReLU6."""

        def __init__(self, cin, cout, k=3, stride=1, groups=1):
            super().__init__(
                nn.Conv2d(cin, cout, k, stride, (k - 1) // 2, groups=groups, bias=False),
                nn.BatchNorm2d(cout),
                nn.ReLU6(inplace=True),
            )

    class InvertedResidual(nn.Module):
        def __init__(self, cin, cout, stride, expand):
            super().__init__()
            hidden = int(round(cin * expand))
            self.use_res = stride == 1 and cin == cout
            layers = [ConvBNAct(cin, hidden, 1)] if expand != 1 else []
            layers += [
                ConvBNAct(hidden, hidden, 3, stride, groups=hidden),
                nn.Conv2d(hidden, cout, 1, bias=False),
                nn.BatchNorm2d(cout),
            ]
            self.conv = nn.Sequential(*layers)

        def forward(self, x):
            return x + self.conv(x) if self.use_res else self.conv(x)

    class MobileNetV2(nn.Module):
        """torchvision.models.mobilenet_v2 (width 1.0); forward -> (pooled 1280-D features, logits or None)."""

        SETTINGS = (
            (1, 16, 1, 1),
            (6, 24, 2, 2),
            (6, 32, 3, 2),
            (6, 64, 4, 2),
            (6, 96, 3, 1),
            (6, 160, 3, 2),
            (6, 320, 1, 1),
        )

        def __init__(self, head: bool = True):
            super().__init__()
            layers, cin = [ConvBNAct(3, 32, stride=2)], 32
            for t, c, n, s in self.SETTINGS:
                for i in range(n):
                    layers.append(InvertedResidual(cin, c, s if i == 0 else 1, t))
                    cin = c
            layers.append(ConvBNAct(cin, 1280, 1))
            self.features = nn.Sequential(*layers)
            self.classifier = nn.Sequential(nn.Dropout(0.2), nn.Linear(1280, NUM_CLASSES)) if head else None

        def forward(self, x):
            f = torch.flatten(F.adaptive_avg_pool2d(self.features(x), 1), 1)
            return f, (self.classifier(f) if self.classifier is not None else None)

    def tf_same_pad(x, k, s):
        """TensorFlow 'SAME' padding (the extra pixel at the bottom/right) for a k x k kernel of stride s."""
        pads = []
        for n in (x.shape[-1], x.shape[-2]):
            total = max((-(-n // s) - 1) * s + k - n, 0)
            pads += [total // 2, total - total // 2]
        return F.pad(x, pads) if any(pads) else x

    class SameConv(nn.Conv2d):
        def forward(self, x):
            return super().forward(tf_same_pad(x, self.kernel_size[0], self.stride[0]))

    def bn(c):
        return nn.BatchNorm2d(c, eps=1e-3)

    class MBConv(nn.Module):
        """EfficientNet-Lite block (no squeeze-excitation, ReLU6), keys of the lukemelas/ML Illustrated port."""

        def __init__(self, cin, cout, k, stride, expand):
            super().__init__()
            hidden = cin * expand
            if expand != 1:
                self._expand_conv, self._bn0 = SameConv(cin, hidden, 1, bias=False), bn(hidden)
            self.expand = expand != 1
            self._depthwise_conv = SameConv(hidden, hidden, k, stride, groups=hidden, bias=False)
            self._bn1 = bn(hidden)
            self._project_conv, self._bn2 = SameConv(hidden, cout, 1, bias=False), bn(cout)
            self.use_res = stride == 1 and cin == cout

        def forward(self, x):
            y = F.relu6(self._bn0(self._expand_conv(x))) if self.expand else x
            y = self._bn2(self._project_conv(F.relu6(self._bn1(self._depthwise_conv(y)))))
            return x + y if self.use_res else y

    class EfficientNetLite0(nn.Module):
        BLOCKS = (
            (1, 3, 1, 1, 32, 16),
            (2, 3, 2, 6, 16, 24),
            (2, 5, 2, 6, 24, 40),
            (3, 3, 2, 6, 40, 80),
            (3, 5, 1, 6, 80, 112),
            (4, 5, 2, 6, 112, 192),
            (1, 3, 1, 6, 192, 320),
        )  # repeats, k, s, e, in, out

        def __init__(self, head: bool = True):
            super().__init__()
            self._conv_stem, self._bn0 = SameConv(3, 32, 3, 2, bias=False), bn(32)
            blocks = []
            for r, k, s, e, cin, cout in self.BLOCKS:
                for i in range(r):
                    blocks.append(MBConv(cin if i == 0 else cout, cout, k, s if i == 0 else 1, e))
            self._blocks = nn.ModuleList(blocks)
            self._conv_head, self._bn1 = SameConv(320, 1280, 1, bias=False), bn(1280)
            self._fc = nn.Linear(1280, NUM_CLASSES) if head else None

        def forward(self, x):
            x = F.relu6(self._bn0(self._conv_stem(x)))
            for b in self._blocks:
                x = b(x)
            f = torch.flatten(F.adaptive_avg_pool2d(F.relu6(self._bn1(self._conv_head(x))), 1), 1)
            return f, (self._fc(f) if self._fc is not None else None)

    class BasicConv2d(nn.Module):
        def __init__(self, cin, cout, k, stride=1, padding=0):
            super().__init__()
            self.conv = nn.Conv2d(cin, cout, k, stride, padding, bias=False)
            self.bn = nn.BatchNorm2d(cout, eps=0.001)

        def forward(self, x):
            return F.relu(self.bn(self.conv(x)), inplace=True)

    class Inception(nn.Module):
        def __init__(self, cin, c1, c3r, c3, c5r, c5, pool):
            super().__init__()
            self.branch1 = BasicConv2d(cin, c1, 1)
            self.branch2 = nn.Sequential(BasicConv2d(cin, c3r, 1), BasicConv2d(c3r, c3, 3, padding=1))
            # torchvision's "5x5" branch is a 3x3 convolution (kept there for weight compatibility)
            self.branch3 = nn.Sequential(BasicConv2d(cin, c5r, 1), BasicConv2d(c5r, c5, 3, padding=1))
            self.branch4 = nn.Sequential(nn.MaxPool2d(3, 1, 1, ceil_mode=True), BasicConv2d(cin, pool, 1))

        def forward(self, x):
            return torch.cat([self.branch1(x), self.branch2(x), self.branch3(x), self.branch4(x)], 1)

    class GoogLeNet(nn.Module):
        """torchvision.models.googlenet without the aux classifiers; forward -> (1024-D pool5, logits or None)."""

        def __init__(self, head: bool = True, transform_input: bool = True):
            super().__init__()
            self.transform_input = transform_input
            self.conv1 = BasicConv2d(3, 64, 7, 2, 3)
            self.maxpool1 = nn.MaxPool2d(3, 2, ceil_mode=True)
            self.conv2 = BasicConv2d(64, 64, 1)
            self.conv3 = BasicConv2d(64, 192, 3, padding=1)
            self.maxpool2 = nn.MaxPool2d(3, 2, ceil_mode=True)
            self.inception3a = Inception(192, 64, 96, 128, 16, 32, 32)
            self.inception3b = Inception(256, 128, 128, 192, 32, 96, 64)
            self.maxpool3 = nn.MaxPool2d(3, 2, ceil_mode=True)
            self.inception4a = Inception(480, 192, 96, 208, 16, 48, 64)
            self.inception4b = Inception(512, 160, 112, 224, 24, 64, 64)
            self.inception4c = Inception(512, 128, 128, 256, 24, 64, 64)
            self.inception4d = Inception(512, 112, 144, 288, 32, 64, 64)
            self.inception4e = Inception(528, 256, 160, 320, 32, 128, 128)
            self.maxpool4 = nn.MaxPool2d(2, 2, ceil_mode=True)
            self.inception5a = Inception(832, 256, 160, 320, 32, 128, 128)
            self.inception5b = Inception(832, 384, 192, 384, 48, 128, 128)
            self.fc = nn.Linear(1024, NUM_CLASSES) if head else None
            mean, std = torch.tensor(IMAGENET_MEAN), torch.tensor(IMAGENET_STD)
            # torchvision's transform_input: ImageNet-normalised input -> the (x - 0.5) / 0.5 the weights expect
            self.register_buffer("_in_scale", (std / 0.5).view(1, 3, 1, 1), persistent=False)
            self.register_buffer("_in_shift", ((mean - 0.5) / 0.5).view(1, 3, 1, 1), persistent=False)

        def forward(self, x):
            if self.transform_input:
                x = x * self._in_scale + self._in_shift
            x = self.maxpool1(self.conv1(x))
            x = self.maxpool2(self.conv3(self.conv2(x)))
            x = self.maxpool3(self.inception3b(self.inception3a(x)))
            for m in (self.inception4a, self.inception4b, self.inception4c, self.inception4d, self.inception4e):
                x = m(x)
            x = self.inception5b(self.inception5a(self.maxpool4(x)))
            f = torch.flatten(F.adaptive_avg_pool2d(x, 1), 1)
            return f, (self.fc(f) if self.fc is not None else None)

    return {
        "mobilenet_v2": Network(MobileNetV2, ("classifier.1.weight", "classifier.1.bias")),
        "efficientnet_lite0": Network(EfficientNetLite0, ("_fc.weight", "_fc.bias")),
        "googlenet": Network(GoogLeNet, ("fc.weight", "fc.bias"), ("aux1.", "aux2.")),
    }


def network(name: str) -> Network:
    """The network of backbone name (a key of backbone.BACKBONES)."""
    try:
        return _networks()[name]
    except KeyError:
        raise ValueError(f"no network {name!r}; known: {', '.join(_networks())}") from None


def build_module(name: str, head: bool = True):
    """A freshly initialised eager module of backbone name (eval mode), in its reference key layout."""
    return network(name).module(head=head).eval()
