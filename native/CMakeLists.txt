# The compiled core, built by pip (scikit-build-core) against the headers and libraries of the installed `pin`
# wheel (cmeel prefix), Eigen from cmeel-eigen, bindings by nanobind. See README "Performance".
cmake_minimum_required(VERSION 3.18)
project(piecewise_adaptive_core LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# a compiler cache where one is installed: a fresh clone then rebuilds from it in seconds
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()
find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)
# the cmeel prefix of the pin wheel: <prefix>/lib/python3.X/site-packages/pinocchio/__init__.py
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import pathlib, pinocchio; print(pathlib.Path(pinocchio.__file__).resolve().parents[4])"
  OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE FOUND_PIN)
if(NOT FOUND_PIN EQUAL 0 OR NOT EXISTS "${CMEEL_PREFIX}/include/pinocchio")
  message(FATAL_ERROR "the pin wheel (Pinocchio's headers) was not found from ${Python_EXECUTABLE}: pip install pin==4.1.0")
endif()
if(NOT EXISTS "${CMEEL_PREFIX}/include/eigen3/Eigen/Core")
  message(FATAL_ERROR "Eigen's headers are not in ${CMEEL_PREFIX}/include/eigen3: pip install cmeel-eigen")
endif()
find_library(PINOCCHIO_LIB pinocchio_default PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
find_library(BOOST_PYTHON_LIB boost_python${Python_VERSION_MAJOR}${Python_VERSION_MINOR} PATHS "${CMEEL_PREFIX}/lib"
  NO_DEFAULT_PATH REQUIRED)

nanobind_add_module(_core NOMINSIZE src/core.cpp src/detect.cpp src/reload.cpp)
target_include_directories(_core SYSTEM PRIVATE "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
# Pinocchio's own interface definitions (pinocchioTargets.cmake of the wheel): the same ABI as its library
target_compile_definitions(_core PRIVATE PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION BOOST_MPL_LIMIT_LIST_SIZE=30
  BOOST_MPL_LIMIT_VECTOR_SIZE=30 BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS BOOST_FUSION_INVOKE_MAX_ARITY=12)
target_link_libraries(_core PRIVATE "${PINOCCHIO_LIB}" "${BOOST_PYTHON_LIB}")
set_target_properties(_core PROPERTIES INSTALL_RPATH "${CMEEL_PREFIX}/lib" BUILD_RPATH "${CMEEL_PREFIX}/lib")
install(TARGETS _core LIBRARY DESTINATION piecewise_adaptive_core)
