# The robot driver's interface package, generated for C and Python only: the project has no
# C++ node (rclpy loads the C type support), and leaving out the C++ generators halves the build.
# Each generator registers itself with rosidl_generate_interfaces when it is found.
cmake_minimum_required(VERSION 3.16)
project(yarp_control_msgs C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_cmake REQUIRED)
find_package(rosidl_generator_type_description REQUIRED)
find_package(rosidl_generator_c REQUIRED)
find_package(rosidl_typesupport_introspection_c REQUIRED)
find_package(rosidl_typesupport_fastrtps_c REQUIRED)
find_package(rosidl_typesupport_c REQUIRED)
find_package(rosidl_generator_py REQUIRED)
# The C type supports find their C++ siblings, which register generators too. Nothing here
# loads C++ type support: find them now, so that they register before the list is filtered.
find_package(rosidl_generator_cpp REQUIRED)
find_package(rosidl_typesupport_introspection_cpp REQUIRED)
find_package(rosidl_typesupport_fastrtps_cpp REQUIRED)
find_package(rosidl_typesupport_cpp REQUIRED)
list(FILTER AMENT_EXTENSIONS_rosidl_generate_idl_interfaces EXCLUDE REGEX "_cpp:")

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Position.msg"
  "msg/PositionDirect.msg"
  "msg/Velocity.msg"
  "srv/GetJointsNames.srv"
  "srv/GetControlModes.srv"
  "srv/SetControlModes.srv"
  "srv/GetAvailableControlModes.srv"
  "srv/GetPosition.srv"
  "srv/GetVelocity.srv"
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()

# The message wheels' exported targets name an include folder of the machine that built them
# (its Python's headers); CMake refuses to generate with a folder that does not exist. Drop such
# folders: the headers they meant are this Python's, which the generator adds itself.
get_property(imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(target IN LISTS imported)
  get_target_property(folders ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(folders)
    set(kept)
    foreach(folder IN LISTS folders)
      if(folder MATCHES "^\\$<" OR EXISTS "${folder}")
        list(APPEND kept "${folder}")
      endif()
    endforeach()
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${kept}")
  endif()
endforeach()
