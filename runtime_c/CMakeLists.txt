# CMake build of the controller, equivalent to runtime_c/Makefile:
#   cmake -S runtime_c -B build/cmake -DCTL_GENERATED=generated/walkerx -DCTL_OSQP=build/osqp
cmake_minimum_required(VERSION 3.16)
project(ctl C)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CTL_GENERATED "${CMAKE_CURRENT_SOURCE_DIR}/../generated/walkerx" CACHE PATH "generated controller folder")
set(CTL_OSQP "${CMAKE_CURRENT_SOURCE_DIR}/../build/osqp" CACHE PATH "OSQP embedded sources (copied from the osqp package)")
get_filename_component(CTL_GENERATED "${CTL_GENERATED}" ABSOLUTE)
get_filename_component(CTL_OSQP "${CTL_OSQP}" ABSOLUTE)

file(GLOB GEN_SRC "${CTL_GENERATED}/*.c")
file(GLOB OSQP_SRC "${CTL_OSQP}/src/*.c")
file(GLOB CTL_SRC "${CMAKE_CURRENT_SOURCE_DIR}/*.c")
set(ALL_SRC ${CTL_SRC} ${GEN_SRC} ${OSQP_SRC})

# Same warning policy as the Makefile: everything is an error; code we do not write is spared
# only the warnings its generator triggers by design.
set(WARN -Wall -Wextra -Werror)
set_source_files_properties(${OSQP_SRC} PROPERTIES COMPILE_OPTIONS
  "-Wno-missing-field-initializers;-Wno-parentheses;-Wno-unused-function;-Wno-unused-parameter;-Wno-empty-body")
foreach(f ${GEN_SRC})
  if(f MATCHES "workspace")
    set_source_files_properties(${f} PROPERTIES COMPILE_OPTIONS
      "-Wno-missing-field-initializers;-Wno-parentheses;-Wno-unused-function;-Wno-unused-parameter;-Wno-empty-body")
  elseif(f MATCHES "_functions")
    set_source_files_properties(${f} PROPERTIES COMPILE_OPTIONS "-Wno-unused-parameter")
  endif()
endforeach()

foreach(kind STATIC SHARED)
  string(TOLOWER ${kind} k)
  add_library(ctl_${k} ${kind} ${ALL_SRC})
  set_target_properties(ctl_${k} PROPERTIES OUTPUT_NAME ctl)
  target_include_directories(ctl_${k} PUBLIC . "${CTL_GENERATED}" "${CTL_OSQP}/inc/public" PRIVATE "${CTL_OSQP}/inc/private")
  target_compile_options(ctl_${k} PRIVATE ${WARN})
  target_link_libraries(ctl_${k} PUBLIC m)
endforeach()
