# Defaults of controller_node.  The controller's own parameters (gains ...) take the defaults
# of its class and are set like these: -p sigma:=0.5, or a section here.
controller_node:
  ros__parameters:
    controller: multileg_ros.example_controllers.phase_feedback:PhaseFeedbackGait
    n_links: 10
    integration_step: 0.01      # sim_node's RK4 step [s]
    max_force: 2000.0           # sim_node's max_force
    lock_step: false            # answer every /clock tick of a lock-step sim_node
