# object_recognition parameters (RecognitionParams, RecognizerNodeParams): their defaults.
backbone: mobilenet_v2     # the network ./apes train trains a bundle on; googlenet loads from a user file
input_size: 224            # network input, px (training; a bundle records its own)
runtime: onnx              # onnx (fast) or torch (eager reference)
threads: 2                 # CPU threads of the network
min_fill: 0.25             # a candidate whose segment fills less of its box is unknown (0: off)
# node
bundle: ""                 # model bundle folder; "" = the shipped default (object_recognition/models/default)
use_masks: false           # grey out what lies outside each candidate's mask in its crop
