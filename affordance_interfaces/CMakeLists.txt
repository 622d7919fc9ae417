cmake_minimum_required(VERSION 3.16)
project(affordance_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TactileContacts.msg"
  "msg/TouchSignal.msg"
  "msg/TouchState.msg"
  "msg/HandState.msg"
  "msg/SurfaceFeatures.msg"
  "msg/ObjectFeatures.msg"
  "msg/ObjectArray.msg"
  "msg/VelocityRange.msg"
  "msg/BehaviorPrimitive.msg"
  "msg/BehaviorPrimitiveArray.msg"
  "msg/BehaviorEvent.msg"
  "msg/ObjectState.msg"
  "msg/RelationInstance.msg"
  "msg/EffectCategory.msg"
  "msg/EffectCategoryArray.msg"
  "srv/PredictEffect.srv"
  "srv/SpawnObject.srv"
  "srv/GetObjectGroundTruth.srv"
  "srv/RunDiscovery.srv"
  "srv/CategorizeEffect.srv"
  "action/ExecuteBehavior.action"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
