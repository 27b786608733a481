cmake_minimum_required(VERSION 3.16)
project(simulation_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Bounds.msg"
  "msg/EntityCategory.msg"
  "msg/EntityFilters.msg"
  "msg/EntityState.msg"
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "msg/TagsFilter.msg"
  "srv/GetEntities.srv"
  "srv/GetEntityState.srv"
  "srv/GetSimulationState.srv"
  "srv/GetSimulatorFeatures.srv"
  "srv/ResetSimulation.srv"
  "srv/SetEntityState.srv"
  "srv/SetSimulationState.srv"
  "srv/StepSimulation.srv"
  "action/SimulateSteps.action"
  DEPENDENCIES geometry_msgs std_msgs action_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
