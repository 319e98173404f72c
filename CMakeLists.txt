# The compiled step (finemotion._step), built by scikit-build-core at install.
#
# Optional: without a C++ compiler the package installs on its Python path, which is the
# reference implementation, and says so in one line.
cmake_minimum_required(VERSION 3.18)
project(finemotion LANGUAGES NONE)

include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  message(STATUS "finemotion: no C++ compiler found: the compiled step is not built, and finemotion runs on its Python path")
  return()
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
# The cmeel prefix (site-packages/cmeel.prefix) that holds both Pinocchio's library and Eigen's
# headers: the build environment's, where pip put pin and cmeel-eigen (an environment's own
# pin, without Eigen, may come first on the path).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c [=[
import pathlib, sys
found = [pathlib.Path(p) / "cmeel.prefix" for p in sys.path if p]
both = [p for p in found if (p / "include/eigen3/Eigen/Core").is_file()
        and (p / "lib/libpinocchio_default.so").is_file()]
print(both[0] if both else "", end="")
]=]
  OUTPUT_VARIABLE FINEMOTION_PIN_PREFIX COMMAND_ERROR_IS_FATAL ANY)
if(NOT FINEMOTION_PIN_PREFIX)
  message(FATAL_ERROR "finemotion: no cmeel prefix with both pin's Pinocchio and cmeel-eigen's Eigen on the build's Python path")
endif()
message(STATUS "finemotion: Pinocchio and Eigen from ${FINEMOTION_PIN_PREFIX}")
set(FINEMOTION_EIGEN_INCLUDE "${FINEMOTION_PIN_PREFIX}/include/eigen3")
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import nanobind; print(nanobind.cmake_dir())"
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_step NB_STATIC NOMINSIZE src/step.cpp src/controller.cpp src/kinematics.cpp src/frontend.cpp src/hardware.cpp)
target_include_directories(_step PRIVATE "${FINEMOTION_PIN_PREFIX}/include" "${FINEMOTION_EIGEN_INCLUDE}")
# The definitions Pinocchio's own CMake configuration gives its users (it is not used: it
# asks for the build-only packages of urdfdom and coal).
target_compile_definitions(_step PRIVATE
  PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30
  BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12)
target_link_libraries(_step PRIVATE
  "${FINEMOTION_PIN_PREFIX}/lib/libpinocchio_default.so"
  "${FINEMOTION_PIN_PREFIX}/lib/libboost_python${Python_VERSION_MAJOR}${Python_VERSION_MINOR}.so")
# At run time the libraries are those of the installed pin (finemotion/ sits beside
# cmeel.prefix in site-packages); importing pinocchio first loads them in any case.
set_target_properties(_step PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_RPATH "${FINEMOTION_PIN_PREFIX}/lib")
install(TARGETS _step LIBRARY DESTINATION finemotion)
