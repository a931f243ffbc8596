# mps2-an386 port (QEMU's Cortex-M4F MPS2 machine): the firmware image, and the on-target
# test images that run the core's tests in the same machine.
include(${CMAKE_CURRENT_LIST_DIR}/../common-cortexm/cortexm.cmake)

add_executable(smadrive-mps2-an386 ${CMAKE_CURRENT_LIST_DIR}/mps2_port.c
                                   ${CMAKE_CURRENT_LIST_DIR}/mps2_pwm.c
                                   ${CMAKE_CURRENT_LIST_DIR}/mps2_system.c
                                   ${CMAKE_CURRENT_LIST_DIR}/mps2_uart.c
                                   ${CMAKE_CURRENT_LIST_DIR}/mps2_flash.c)
target_include_directories(smadrive-mps2-an386 PRIVATE ${CMAKE_CURRENT_LIST_DIR} ${SMA_CORE_INCLUDE})
# GNU C for the range designator of the vector table.
set_target_properties(smadrive-mps2-an386 PROPERTIES C_EXTENSIONS ON)
target_compile_options(smadrive-mps2-an386 PRIVATE ${SMA_WARNINGS})
sma_cortexm_image(smadrive-mps2-an386 ${CMAKE_CURRENT_LIST_DIR}/mps2.ld)

add_subdirectory(${CMAKE_CURRENT_LIST_DIR}/../../tests/target ${CMAKE_CURRENT_BINARY_DIR}/target-tests)
