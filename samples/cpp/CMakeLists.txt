# samples/cpp: the engine-style game loop on the tracker. Standalone with
# find_package(PhysiInter) (CMAKE_PREFIX_PATH = an SDK from scripts/dist.sh), or from a parent
# project through add_subdirectory() once the parent defines PhysiInter::physiinter.
cmake_minimum_required(VERSION 3.16)
project(physiinter_cpp_samples CXX)
if(NOT TARGET PhysiInter::physiinter)
  find_package(PhysiInter 0.1 CONFIG REQUIRED)
endif()
add_executable(game_loop game_loop.cpp)
target_compile_features(game_loop PRIVATE cxx_std_17)
target_link_libraries(game_loop PRIVATE PhysiInter::physiinter)
