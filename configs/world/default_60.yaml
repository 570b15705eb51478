# The default world with three times its training plans: 4 room categories x 70 floor plans
# (60 train / 5 val / 5 test). A plan is drawn from (seed, category, split, index), so plans
# 0-19 of each training split and every val and test plan are the default world's: the same
# unseen test plans, more training diversity (issue: the paper's effect, data diversity).
# Every key is documented in src/activeview/world/config.py.
name: default_60
seed: 0
categories: [bathroom, bedroom, kitchen, living_room]
splits: {train: 60, val: 5, test: 5}
grid:
  cell_size: 0.30        # metres, as in the paper
  n_headings: 12         # 30-degree rotations
  robot_radius: 0.18
camera:
  resolution: 96         # square views; the paper leaves the image size open
  fov_deg: 90.0
  height: 1.2
  pitch_deg: -10.0
  near: 0.05
  max_depth: 10.0
layout:
  room_scale: 1.0
  clutter: 1.0
  partition_probability: 0.5
  l_shape_probability: 0.4
episodes:                # the paper's initial-pose rules (Section V-A)
  max_reward: 0.2
  min_box_area_at_300: 200.0
  min_distance: 3.0
detector:
  weights: builtin       # or the path of weights written by `activeview detector fit`
  score_threshold: 0.05
  max_detections: 16
  batch_size: 64
