# C tests of the controller FMUs' FMI behaviour (ctest; ASan/UBSan with -DSANITIZE=ON) and the
# C timing of one controller step (benchmarks/bench_controllers.py runs it).
include(${PROJECT_SOURCE_DIR}/fmu_src/tests/c_test.cmake)
foreach(ctl rac torque_optimal)
  set(res ${CMAKE_BINARY_DIR}/test_resources/${ctl}_controller)
  file(MAKE_DIRECTORY ${res})
  configure_file(${DUALARM_ROBOT_URDF} ${res}/robot.urdf COPYONLY)
  set(defs "")
  if(ctl STREQUAL "torque_optimal")
    set(defs CTL_TEST_TORQUE_OPTIMAL=1)
  endif()
  # the FMI behaviour, the divergence diagnostics (URDF limits, singular tasks), the state fuzz
  foreach(t "fmi;;test_fmi_controller.c" "limits;_limits;test_controller_limits.c"
            "state_fuzz;_state_fuzz;test_state_fuzz_controller.c")
    list(GET t 0 kind)
    list(GET t 1 suffix)
    list(GET t 2 source)
    add_c_test(test_${kind}_${ctl} NAME fmi_${ctl}_controller${suffix}
      SOURCES ${source} $<TARGET_OBJECTS:${ctl}_obj> ${FMI2_LAYER_OBJECTS}
      INCLUDES ${SCENARIO_HEADER_DIR} ${PROJECT_SOURCE_DIR}/fmu_src/fmi/tests
      LIBRARIES task control_law rbd_core SUNDIALS::generic_static
      DEFINITIONS ${defs}
      ARGS ${res}/)
  endforeach()

  add_executable(bench_${ctl}_controller bench_controller.c $<TARGET_OBJECTS:${ctl}_obj>
                 ${FMI2_LAYER_OBJECTS})
  target_link_libraries(bench_${ctl}_controller PRIVATE task control_law rbd_core
                        SUNDIALS::generic_static m)
  target_include_directories(bench_${ctl}_controller PRIVATE ${SCENARIO_HEADER_DIR})
  target_compile_definitions(bench_${ctl}_controller PRIVATE ${defs})
  set_target_properties(bench_${ctl}_controller PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endforeach()
