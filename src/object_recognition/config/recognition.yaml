# object_recognition parameters (RecognitionParams, RecognizerNodeParams): thesis defaults (DESIGN.md table).
backbone: mobilenet_v2     # ImageNet-pretrained weights from a PyPI wheel; googlenet loads from a user file
input_size: 224            # network input, px (training; a bundle records its own)
cluster_threshold: 10.0    # tau_h for raw GoogLeNet pool5; recalibrated per backbone
cluster_min_size: 150      # tau_c: cluster size that becomes a new class
unknown_label: unknown
# node
bundle: ""                 # model bundle folder; "" = the shipped default (object_recognition/models/default)
runtime: onnx              # onnx (fast) or torch (eager reference)
threads: 2                 # CPU threads of the network
use_masks: false           # grey out what lies outside each candidate's mask in its crop
min_fill: 0.25             # a candidate whose segment fills less of its box is unknown (0: off)
