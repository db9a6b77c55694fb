# Shared part of the controller FMUs: robot-side task quantities (rigid-body core), FMI
# variables, input checks, latching and diagnostics. Static, PIC, hidden (linked into each FMU).
add_library(ctl_task STATIC task.c)
target_include_directories(ctl_task PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${FMI_LAYER_DIR}
                                           ${FMI_HEADERS_DIR} ${SCENARIO_HEADER_DIR})
target_link_libraries(ctl_task PUBLIC control_law rbd_core m)
add_dependencies(ctl_task scenario_defaults)
