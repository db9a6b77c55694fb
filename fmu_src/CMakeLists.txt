# Rigid-body core (static library shared by all FMUs), shared FMI 2.0 layer, plant FMU.
set(DUALARM_ROBOT_URDF "${CMAKE_SOURCE_DIR}/scenarios/dual_arm_space_robot.urdf" CACHE FILEPATH
    "Robot model packed into every FMU's resources/robot.urdf")
set(DUALARM_SCENARIO "${CMAKE_SOURCE_DIR}/scenarios/paper_scenario.toml" CACHE FILEPATH
    "Scenario whose numbers become the FMUs' parameter start values")

# Scenario defaults as a generated header: the numbers of the TOML, never retyped, mapped and
# converted to SI by the table the master also reads (cosim/parameters.py).
set(SCENARIO_HEADER_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_command(OUTPUT ${SCENARIO_HEADER_DIR}/scenario_defaults.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${SCENARIO_HEADER_DIR}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/gen_scenario_header.py
          ${DUALARM_SCENARIO} ${SCENARIO_HEADER_DIR}/scenario_defaults.h
  DEPENDS ${DUALARM_SCENARIO} ${CMAKE_CURRENT_SOURCE_DIR}/tools/gen_scenario_header.py
          ${PROJECT_SOURCE_DIR}/cosim/parameters.py
  VERBATIM)
add_custom_target(scenario_defaults DEPENDS ${SCENARIO_HEADER_DIR}/scenario_defaults.h)
set(SCENARIO_HEADER_DIR ${SCENARIO_HEADER_DIR} PARENT_SCOPE)

add_subdirectory(core)
include(fmi/fmu.cmake)

add_fmu(plant IDENTIFIER space_robot_plant
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/plant/model.c ${CMAKE_CURRENT_SOURCE_DIR}/plant/structure.c
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/plant ${SCENARIO_HEADER_DIR}
  LIBRARIES rbd_core SUNDIALS::arkode_static SUNDIALS::cvode_static SUNDIALS::nvecserial_static
            SUNDIALS::sunnonlinsolfixedpoint_static SUNDIALS::generic_static
  ROBOT_URDF ${DUALARM_ROBOT_URDF})
add_dependencies(plant_obj scenario_defaults)

# C tests of the FMI behaviour (state machine, errors, FMU state, instances, leaks) through the
# FMI 2.0 (fmi2_functions.c) and the FMI 3.0 entry points (fmi3_functions.c).
include(tests/c_test.cmake)
set(PLANT_TEST_RESOURCES ${CMAKE_BINARY_DIR}/test_resources/plant)
file(MAKE_DIRECTORY ${PLANT_TEST_RESOURCES})
configure_file(${DUALARM_ROBOT_URDF} ${PLANT_TEST_RESOURCES}/robot.urdf COPYONLY)
set(PLANT_TEST_LIBRARIES rbd_core SUNDIALS::arkode_static SUNDIALS::cvode_static SUNDIALS::nvecserial_static
    SUNDIALS::sunnonlinsolfixedpoint_static SUNDIALS::generic_static)
add_c_test(test_fmi_plant NAME fmi_plant
  SOURCES fmi/tests/test_fmi_plant.c $<TARGET_OBJECTS:plant_obj> ${FMI2_LAYER_OBJECTS}
  INCLUDES fmi fmi/tests ${FMI_HEADERS_DIR} LIBRARIES ${PLANT_TEST_LIBRARIES}
  ARGS ${PLANT_TEST_RESOURCES}/)
add_c_test(test_state_fuzz_plant NAME fmi_plant_state_fuzz
  SOURCES fmi/tests/test_state_fuzz_plant.c $<TARGET_OBJECTS:plant_obj> ${FMI2_LAYER_OBJECTS}
  INCLUDES fmi fmi/tests core ${FMI_HEADERS_DIR} LIBRARIES ${PLANT_TEST_LIBRARIES}
  ARGS ${PLANT_TEST_RESOURCES}/)
if(TARGET plant_mdgen) # the variable names a robot gives, at instantiation and in fmu_mdgen
  add_c_test(test_fmi_names NAME fmi_plant_variable_names
    SOURCES fmi/tests/test_fmi_names.c $<TARGET_OBJECTS:plant_obj> ${FMI2_LAYER_OBJECTS}
    INCLUDES fmi fmi/tests ${FMI_HEADERS_DIR} LIBRARIES ${PLANT_TEST_LIBRARIES}
    ARGS ${PLANT_TEST_RESOURCES}/ $<TARGET_FILE:plant_mdgen>)
endif()
add_c_test(test_fmi3_plant NAME fmi3_plant
  SOURCES fmi/tests/test_fmi3_plant.c $<TARGET_OBJECTS:plant_obj> ${FMI3_LAYER_OBJECTS}
  INCLUDES fmi fmi/tests ${FMI_HEADERS_DIR} LIBRARIES ${PLANT_TEST_LIBRARIES}
  ARGS ${PLANT_TEST_RESOURCES}/)
