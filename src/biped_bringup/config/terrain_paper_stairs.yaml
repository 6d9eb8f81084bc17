# The paper's stairs terrain (Li & Nguyen, Sec. VI): 2.4 m of stairs 0.020-0.075 m high, at most 0.055 m between
# consecutive stairs (and from the floor to the first). Same values as biped_sim.terrain.paper_stairs().
# Each step is a box from z = 0 to z = height, starting where the previous one ends; the floor (z = 0) goes on after.
type: stairs
stairs:
  start_x: 0.5      # m, world x of the first step's front edge (the robot starts at x = 0)
  width: 2.0        # m, extent in y, centred on y = 0
  steps:            # length: m along +x, in (0, 5]; height: m above the floor, in [0, 0.2]
    - {length: 0.30, height: 0.040}
    - {length: 0.30, height: 0.075}
    - {length: 0.30, height: 0.020}
    - {length: 0.30, height: 0.060}
    - {length: 0.30, height: 0.030}
    - {length: 0.30, height: 0.070}
    - {length: 0.30, height: 0.045}
    - {length: 0.30, height: 0.025}
