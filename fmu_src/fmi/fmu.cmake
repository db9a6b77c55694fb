# add_fmu(<target> IDENTIFIER <id> SOURCES ... [LIBRARIES ...] [INCLUDES ...]
#         [ROBOT_URDF <file>] [RESOURCES <file> ...])
# Builds <id>.so from the model sources and the shared FMI 2.0 layer, runs the same code in
# <target>_mdgen to write modelDescription.xml (GUID derived from it), and zips <id>.fmu into
# FMU_OUTPUT_DIR with binaries/linux64/<id>.so and resources/ (robot.urdf + RESOURCES).
# The same model objects are linked a second time with the FMI 3.0 layer (<target>_fmi3) and
# packaged as <id>_fmi3.fmu (FMI 3.0 Co-Simulation, binaries/x86_64-linux/<id>.so, the 3.0
# description written by `<target>_mdgen --fmi3`, instantiationToken derived from it).
set(FMI_LAYER_DIR ${CMAKE_CURRENT_LIST_DIR})

if(NOT TARGET fmi2_layer)
  add_library(fmi2_layer OBJECT
    ${FMI_LAYER_DIR}/fmi2_functions.c
    ${FMI_LAYER_DIR}/fmu_core.c
    ${FMI_LAYER_DIR}/vartable.c
    ${FMI_LAYER_DIR}/log.c
    ${FMI_LAYER_DIR}/model_description.c)
  target_include_directories(fmi2_layer PUBLIC ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
endif()
if(NOT TARGET fmi3_layer)
  add_library(fmi3_layer OBJECT
    ${FMI_LAYER_DIR}/fmi3_functions.c
    ${FMI_LAYER_DIR}/fmu_core.c
    ${FMI_LAYER_DIR}/vartable.c
    ${FMI_LAYER_DIR}/log.c
    ${FMI_LAYER_DIR}/model_description.c)
  target_include_directories(fmi3_layer PUBLIC ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
endif()

function(add_fmu target)
  cmake_parse_arguments(F "" "IDENTIFIER;ROBOT_URDF" "SOURCES;LIBRARIES;INCLUDES;RESOURCES" ${ARGN})
  add_library(${target}_obj OBJECT ${F_SOURCES})
  target_include_directories(${target}_obj PRIVATE ${F_INCLUDES} ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
  target_link_libraries(${target}_obj PRIVATE ${F_LIBRARIES})

  add_library(${target} SHARED $<TARGET_OBJECTS:${target}_obj> $<TARGET_OBJECTS:fmi2_layer>)
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${F_IDENTIFIER} PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmu_binaries)
  # Static SUNDIALS and core, all hidden: only the fmi2* functions are exported.
  target_link_libraries(${target} PRIVATE ${F_LIBRARIES} m)
  target_link_options(${target} PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)

  add_executable(${target}_mdgen ${FMI_LAYER_DIR}/mdgen_main.c $<TARGET_OBJECTS:${target}_obj>
                 $<TARGET_OBJECTS:fmi2_layer>)
  target_include_directories(${target}_mdgen PRIVATE ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
  target_link_libraries(${target}_mdgen PRIVATE ${F_LIBRARIES} m)

  set(stage ${CMAKE_BINARY_DIR}/fmu_stage/${F_IDENTIFIER})
  set(fmu ${FMU_OUTPUT_DIR}/${F_IDENTIFIER}.fmu)
  set(copy_resources "")
  foreach(r ${F_RESOURCES})
    list(APPEND copy_resources COMMAND ${CMAKE_COMMAND} -E copy ${r} ${stage}/resources/)
  endforeach()
  add_custom_command(OUTPUT ${fmu}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/binaries/linux64 ${stage}/resources
            ${FMU_OUTPUT_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${target}> ${stage}/binaries/linux64/
    COMMAND ${CMAKE_COMMAND} -E copy ${F_ROBOT_URDF} ${stage}/resources/robot.urdf
    ${copy_resources}
    COMMAND $<TARGET_FILE:${target}_mdgen> ${stage}/resources ${stage}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E rm -f ${fmu}
    COMMAND ${CMAKE_COMMAND} -E chdir ${stage} ${CMAKE_COMMAND} -E tar cf ${fmu} --format=zip
            modelDescription.xml binaries resources
    DEPENDS ${target} ${target}_mdgen ${F_ROBOT_URDF} ${F_RESOURCES}
    COMMENT "Packaging ${F_IDENTIFIER}.fmu"
    VERBATIM)
  add_custom_target(${target}_fmu ALL DEPENDS ${fmu})

  # FMI 3.0: the same model objects with the FMI 3.0 entry points; only fmi3* exported.
  add_library(${target}_fmi3 SHARED $<TARGET_OBJECTS:${target}_obj> $<TARGET_OBJECTS:fmi3_layer>)
  set_target_properties(${target}_fmi3 PROPERTIES OUTPUT_NAME ${F_IDENTIFIER} PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmu_binaries_fmi3)
  target_link_libraries(${target}_fmi3 PRIVATE ${F_LIBRARIES} m)
  target_link_options(${target}_fmi3 PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)

  set(stage3 ${CMAKE_BINARY_DIR}/fmu_stage_fmi3/${F_IDENTIFIER})
  set(fmu3 ${FMU_OUTPUT_DIR}/${F_IDENTIFIER}_fmi3.fmu)
  set(copy_resources3 "")
  foreach(r ${F_RESOURCES})
    list(APPEND copy_resources3 COMMAND ${CMAKE_COMMAND} -E copy ${r} ${stage3}/resources/)
  endforeach()
  add_custom_command(OUTPUT ${fmu3}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage3}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage3}/binaries/x86_64-linux ${stage3}/resources
            ${FMU_OUTPUT_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${target}_fmi3> ${stage3}/binaries/x86_64-linux/
    COMMAND ${CMAKE_COMMAND} -E copy ${F_ROBOT_URDF} ${stage3}/resources/robot.urdf
    ${copy_resources3}
    COMMAND $<TARGET_FILE:${target}_mdgen> --fmi3 ${stage3}/resources ${stage3}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E rm -f ${fmu3}
    COMMAND ${CMAKE_COMMAND} -E chdir ${stage3} ${CMAKE_COMMAND} -E tar cf ${fmu3} --format=zip
            modelDescription.xml binaries resources
    DEPENDS ${target}_fmi3 ${target}_mdgen ${F_ROBOT_URDF} ${F_RESOURCES}
    COMMENT "Packaging ${F_IDENTIFIER}_fmi3.fmu (FMI 3.0)"
    VERBATIM)
  add_custom_target(${target}_fmi3_fmu ALL DEPENDS ${fmu3})
endfunction()
