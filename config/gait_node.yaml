# Defaults of gait_node: the paper's gaits (section 3.2).
gait_node:
  ros__parameters:
    gait: constant              # constant, direct or retrograde
    n_links: 10
    amplitude: 1.1
    offset: 1.1
    period: 6.0                 # [s of simulated time]
    phase_lag: 0.6283185307179586   # 2 pi / 10 per link; its sign comes from the gait
    max_force: 2000.0           # sim_node's max_force: amplitude + |offset| may not exceed it
    publish_rate: 100.0         # commands per second of the node's clock
    lock_step: false            # answer every /clock tick of a lock-step sim_node
