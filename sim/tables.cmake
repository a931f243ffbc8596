# Pattern tables for the shipped scenes, compiled by the tools' compiler (the venv's smadrive,
# installed by scripts/setup) into build/<preset>/sim/tables/. Target: sim_tables.
set(SMADRIVE ${SMA_ROOT}/.venv/bin/smadrive CACHE FILEPATH "smadrive compiler for the twin's tables")
set(SMATWIN_PATTERN_SOURCE ${SMA_ROOT}/tools/patterns/circular.toml)
# Step intervals the scenes use (the bench compiles its sweep tables itself: some patterns are
# refused by the coil limits at short steps, e.g. BG at 0.1 s breaks the cooldown).
set(SMATWIN_STEPS 0.2 0.3 0.6)
set(SMATWIN_TABLE_FILES)
file(MAKE_DIRECTORY ${SMATWIN_TABLES_DIR})
file(GLOB SMATWIN_TOOLS_PY CONFIGURE_DEPENDS ${SMA_ROOT}/tools/smadrive/*.py)
foreach(step ${SMATWIN_STEPS})
  set(out ${SMATWIN_TABLES_DIR}/circular-${step}s.bin)
  add_custom_command(OUTPUT ${out}
    COMMAND ${SMADRIVE} compile ${SMATWIN_PATTERN_SOURCE} -o ${out} --step ${step}s
    DEPENDS ${SMATWIN_PATTERN_SOURCE} ${SMATWIN_TOOLS_PY}
    COMMENT "smadrive compile circular.toml --step ${step}s" VERBATIM)
  list(APPEND SMATWIN_TABLE_FILES ${out})
endforeach()
set(out ${SMATWIN_TABLES_DIR}/circular.bin)
add_custom_command(OUTPUT ${out}
  COMMAND ${SMADRIVE} compile ${SMATWIN_PATTERN_SOURCE} -o ${out}
  DEPENDS ${SMATWIN_PATTERN_SOURCE} ${SMATWIN_TOOLS_PY}
  COMMENT "smadrive compile circular.toml" VERBATIM)
list(APPEND SMATWIN_TABLE_FILES ${out})
set(SMATWIN_STEEL_SOURCE ${SMA_ROOT}/tools/patterns/circular-steel.toml)
set(out ${SMATWIN_TABLES_DIR}/circular-steel.bin)
add_custom_command(OUTPUT ${out}
  COMMAND ${SMADRIVE} compile ${SMATWIN_STEEL_SOURCE} -o ${out}
  DEPENDS ${SMATWIN_STEEL_SOURCE} ${SMATWIN_TOOLS_PY}
  COMMENT "smadrive compile circular-steel.toml" VERBATIM)
list(APPEND SMATWIN_TABLE_FILES ${out})
if(EXISTS ${SMADRIVE})
  add_custom_target(sim_tables ALL DEPENDS ${SMATWIN_TABLE_FILES})
else()
  message(WARNING "sim: ${SMADRIVE} not found (run scripts/setup): the scenes' tables are not "
                  "built; the twin's own tests use synthetic tables and still run")
  add_custom_target(sim_tables DEPENDS ${SMATWIN_TABLE_FILES})
endif()
# The spherical robot's table (22 channels): tools/patterns/sphere.toml -> sphere.bin.
set(SMATWIN_SPHERE_SOURCE ${SMA_ROOT}/tools/patterns/sphere.toml)
set(out ${SMATWIN_TABLES_DIR}/sphere.bin)
add_custom_command(OUTPUT ${out}
  COMMAND ${SMADRIVE} compile ${SMATWIN_SPHERE_SOURCE} -o ${out}
  DEPENDS ${SMATWIN_SPHERE_SOURCE} ${SMATWIN_TOOLS_PY}
  COMMENT "smadrive compile sphere.toml" VERBATIM)
add_custom_target(sim_tables_sphere DEPENDS ${out})
add_dependencies(sim_tables sim_tables_sphere)
