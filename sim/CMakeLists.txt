# Digital twin of the circular robot: library, smatwin CLI, tables for the scenes, tests.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

set(SMATWIN_SOURCES
  src/toml.cpp src/scene_reader.cpp src/scene_parse.cpp src/model.cpp src/ldl.cpp
  src/forces_shell.cpp src/forces_coil.cpp src/contact.cpp src/drive.cpp src/integrators.cpp src/sim.cpp src/npy.cpp)
add_library(smatwin_core STATIC ${SMATWIN_SOURCES})
target_include_directories(smatwin_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(smatwin_core PUBLIC sma_core Eigen3::Eigen)
target_compile_options(smatwin_core PRIVATE -Wall -Wextra -Werror -Wshadow)
# The twin is a hot loop: optimise it whatever the preset's build type.
target_compile_options(smatwin_core PRIVATE -O2)

# The spherical robot (three steel rings, 22 coils) on the same drive and solver pieces.
add_library(smatwin_sphere STATIC src/sphere/sphere_scene.cpp src/sphere/sphere_model.cpp
  src/sphere/sphere_forces.cpp src/sphere/sphere_sim.cpp src/sphere/sphere_cli.cpp
  src/sphere/sphere_selfcontact.cpp)
target_link_libraries(smatwin_sphere PUBLIC smatwin_core)
target_compile_options(smatwin_sphere PRIVATE -Wall -Wextra -Werror -Wshadow -O2)

set(SMATWIN_TABLES_DIR ${CMAKE_CURRENT_BINARY_DIR}/tables)
add_executable(smatwin src/main.cpp)
target_link_libraries(smatwin PRIVATE smatwin_core smatwin_sphere smatwin_serve)
target_compile_options(smatwin PRIVATE -Wall -Wextra -Werror -O2)
target_compile_definitions(smatwin PRIVATE SMATWIN_TABLES_DIR="${SMATWIN_TABLES_DIR}")

include(tables.cmake)
add_subdirectory(tests)
add_subdirectory(serve)
