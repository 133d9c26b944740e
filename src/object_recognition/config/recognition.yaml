# object_recognition parameters: thesis defaults (DESIGN.md table).
backbone: mobilenet_v2     # ImageNet-pretrained weights from a PyPI wheel; googlenet loads from a user file
input_size: 224            # network input, px
cluster_threshold: 10.0    # tau_h for raw GoogLeNet pool5; recalibrated per backbone
cluster_min_size: 150      # tau_c: cluster size that becomes a new class
unknown_label: unknown
