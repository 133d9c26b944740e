# One object candidate: a segment that stayed spatio-temporally coherent for at least coherence_lifespan frames
# (thesis ch. 2.1). Directions are viewing directions of the head (docs/design.md, "Frames and units").
uint32 id                           # track id, stable across frames while the segment is tracked
float64 pan                         # viewing direction of the centroid: yaw about base z, rad, positive left
float64 tilt                        # viewing direction of the centroid: elevation, rad, positive up, 0 = horizon
float64 angular_radius              # angular radius of the segment's enclosing disk, rad (the APF's rho)
float64 solid_angle                 # solid angle covered by the segment, sr (the APF's a)
uint32 area_px                      # pixel area in the source image, px
float32[3] mean_rgb                 # mean colour, RGB, each in [0, 1]
uint32 lifespan                     # frames since the track was first seen, frames
float64 range                       # distance from the head along (pan, tilt), m: median of the registered depth
                                    # image over the segment (apes_common.depth); NaN (or 0) without depth
sensor_msgs/RegionOfInterest bbox   # bounding box in the source image, px
sensor_msgs/Image mask              # mono8 mask of the bbox region (255 = segment); empty (0x0) when not sent
