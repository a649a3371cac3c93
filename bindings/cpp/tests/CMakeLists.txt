# Builds the C++ wrapper test the way a host project does: either standalone with
# find_package(PhysiInter) (CMAKE_PREFIX_PATH = an SDK from scripts/dist.sh) or through
# add_subdirectory() from a parent that already defines PhysiInter::physiinter.
cmake_minimum_required(VERSION 3.16)
project(physiinter_cpp_tests CXX)
if(NOT TARGET PhysiInter::physiinter)
  find_package(PhysiInter 0.1 CONFIG REQUIRED)
endif()
add_executable(test_wrapper test_wrapper.cpp)
target_compile_features(test_wrapper PRIVATE cxx_std_17)
target_link_libraries(test_wrapper PRIVATE PhysiInter::physiinter)
add_executable(test_tracker test_tracker.cpp)
target_compile_features(test_tracker PRIVATE cxx_std_17)
target_link_libraries(test_tracker PRIVATE PhysiInter::physiinter)
if(TARGET PhysiInter::physiinter_static)
  add_executable(test_wrapper_static test_wrapper.cpp)
  target_compile_features(test_wrapper_static PRIVATE cxx_std_17)
  target_link_libraries(test_wrapper_static PRIVATE PhysiInter::physiinter_static)
endif()
