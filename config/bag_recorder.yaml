# Defaults of bag_recorder.
bag_recorder:
  ros__parameters:
    output: ''                  # directory of the new bag (required)
    topics: [joint_states, head_pose, head_twist, applied_forces, link_forces, /clock]
    storage: mcap               # mcap or sqlite3
    label: ''                   # stored as custom data, e.g. the gait
