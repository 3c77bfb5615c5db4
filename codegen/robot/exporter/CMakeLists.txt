# The robot-layer exporter: URDF -> Pinocchio templated on casadi::SX -> saved casadi Functions.
# Built once against the pinned PyPI wheels (pin[build], casadi) and cached under build/.
cmake_minimum_required(VERSION 3.16)
project(robot_exporter CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(pinocchio REQUIRED)
find_package(casadi REQUIRED)
# Two heavy translation units (kinematics, dynamics) so that both cores compile at once.
add_executable(robot_exporter main.cpp export_kinematics.cpp export_dynamics.cpp)
target_link_libraries(robot_exporter PRIVATE pinocchio::pinocchio casadi::casadi)
target_compile_options(robot_exporter PRIVATE -Wall -Wextra)
