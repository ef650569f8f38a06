# skeleton: BVH and character files (glTF, FBX, COLLADA through assimp), kinematics, canonical
# form, features, describer. Eigen, yaml-cpp, assimp and the header-only nlohmann-json
# (manifests) only: this library must never link LibTorch.
file(GLOB SKELETON_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_skeleton STATIC ${SKELETON_SOURCES})
target_include_directories(anyrig_skeleton PUBLIC "${CMAKE_SOURCE_DIR}")
find_package(nlohmann_json 3 REQUIRED)
find_package(assimp 5 REQUIRED)
target_link_libraries(anyrig_skeleton PUBLIC Eigen3::Eigen yaml-cpp
                      PRIVATE nlohmann_json::nlohmann_json assimp::assimp)
