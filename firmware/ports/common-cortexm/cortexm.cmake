# Shared Cortex-M4F build rules of the arm ports and the target tests: flags, the core built
# for the M4 once, and an image helper that links, writes .bin/.hex and prints the sizes.
# Included by each port and the target tests; variables are per directory, targets global.

set(SMA_CM_DIR ${CMAKE_CURRENT_LIST_DIR})
set(SMA_CM_CPU_FLAGS -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
set(SMA_CM_C_FLAGS ${SMA_CM_CPU_FLAGS} -Os -g -ffunction-sections -fdata-sections
    -fno-common -fno-builtin-printf)
set(SMA_CM_LINK_FLAGS ${SMA_CM_CPU_FLAGS} -nostdlib -Wl,--gc-sections -Wl,--no-warn-rwx-segments)

# The portable core, compiled once for the M4 (same sources as the host's sma_core).
if(NOT TARGET sma_core_m4)
  add_library(sma_core_m4 STATIC ${SMA_CORE_SOURCES})
  target_include_directories(sma_core_m4 PUBLIC ${SMA_CORE_INCLUDE})
  target_compile_options(sma_core_m4 PRIVATE ${SMA_CM_C_FLAGS} ${SMA_WARNINGS} -Wno-error)
endif()

# Startup, semihosting and the minimal libc every image links.
if(NOT TARGET sma_cortexm)
  add_library(sma_cortexm STATIC ${SMA_CM_DIR}/startup.c ${SMA_CM_DIR}/semihost.c
                                 ${SMA_CM_DIR}/cm_libc.c)
  target_include_directories(sma_cortexm PUBLIC ${SMA_CM_DIR})
  target_compile_options(sma_cortexm PRIVATE ${SMA_CM_C_FLAGS} ${SMA_WARNINGS})
endif()

# sma_cortexm_image(TARGET LDSCRIPT): link flags, map file, .bin/.hex and a size report.
function(sma_cortexm_image target ldscript)
  set_target_properties(${target} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${ldscript})
  target_compile_options(${target} PRIVATE ${SMA_CM_C_FLAGS})
  target_link_options(${target} PRIVATE ${SMA_CM_LINK_FLAGS} -T${ldscript}
                      -Wl,-Map=$<TARGET_FILE_DIR:${target}>/${target}.map)
  # Nothing references the vector table but the hardware: pull it (and the startup) in.
  target_link_options(${target} PRIVATE -Wl,--undefined=cm_core_vectors)
  target_link_libraries(${target} PRIVATE sma_core_m4 sma_cortexm gcc)
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_OBJCOPY} -O binary --gap-fill 0xFF $<TARGET_FILE:${target}>
            $<TARGET_FILE_DIR:${target}>/${target}.bin
    COMMAND ${CMAKE_OBJCOPY} -O ihex $<TARGET_FILE:${target}>
            $<TARGET_FILE_DIR:${target}>/${target}.hex
    COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${target}>
    VERBATIM)
endfunction()
