# Directions worth another look at a base point (the gaze loop's second looks): the place model's objects seen
# but not yet named coherently. The exploration node looks at them once its explorer is done.
Header header                       # frame_id: base frame of the directions
uint32 base_point                   # the base point the directions belong to
uint32 fixations                    # the report takes the first `fixations` fixations of the base point into account
float64[] pan                       # rad, positive left
float64[] tilt                      # rad, positive up
