# An object candidate with the recogniser's label and CNN feature (thesis ch. 3.1, 4).
attentive_robot/ObjectCandidate candidate
string label                        # class name; 'unknown' when rejected
float32 probability                 # probability of the label, in [0, 1]
float32[] feature                   # feature vector of the backbone's pooled layer (unitless)
