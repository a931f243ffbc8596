# mps2-an386 port (QEMU's Cortex-M4F MPS2 machine): the firmware image, and the on-target
# test images that run the core's tests in the same machine.
include(${CMAKE_CURRENT_LIST_DIR}/../common-cortexm/cortexm.cmake)

add_subdirectory(${CMAKE_CURRENT_LIST_DIR}/../../tests/target ${CMAKE_CURRENT_BINARY_DIR}/target-tests)
