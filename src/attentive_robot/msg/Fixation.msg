# A fixation of the visual exploration: the gaze settled at a critical point of the APF (thesis ch. 2.2).
Header header                       # stamp: when the head settled; frame_id: base frame of the directions
uint32 index                        # k, the movement index within the base point, 0-based
uint32 base_point                   # index of the base point the robot stands at
float64 pan                         # fixated viewing direction, rad, positive left
float64 tilt                        # fixated viewing direction, rad, positive up
string source                       # what chose it: apf, apf_alternative, centroid, memory, coverage (the explorer)
                                    # or second_look (a look again at what the place model has not named yet)
uint32[] uninhibited_ids            # ids of the candidates whose APF produced this fixation
ObjectCandidate[] candidates        # candidates in view at the fixation (masks in image coordinates)
sensor_msgs/Image image             # the image the candidates came from
sensor_msgs/CameraInfo camera_info  # the camera model of that image
