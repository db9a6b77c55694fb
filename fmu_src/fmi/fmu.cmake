# add_fmu(<target> IDENTIFIER <id> SOURCES ... [LIBRARIES ...] [INCLUDES ...]
#         [ROBOT_URDF <file>] [RESOURCES <file> ...])
# Compiles the model sources once (<target>_obj) and links them twice: with the FMI 2.0 entry
# points into <target> and with the FMI 3.0 ones into <target>_fmi3 (both <id>.so). <target>_mdgen
# runs the same model code to write each version's modelDescription.xml (the GUID /
# instantiationToken derived from it). The FMUs are zipped into FMU_OUTPUT_DIR: <id>.fmu (FMI 2.0,
# binaries/linux64/) and <id>_fmi3.fmu (FMI 3.0 Co-Simulation, binaries/x86_64-linux/), each with
# resources/robot.urdf and RESOURCES.
#
# Targets that link an FMI layer themselves (the C tests) take ${FMI2_LAYER_OBJECTS} or
# ${FMI3_LAYER_OBJECTS}: the entry points of that version and the shared layer (fmi_common).
set(FMI_LAYER_DIR ${CMAKE_CURRENT_LIST_DIR})

if(NOT TARGET fmi_common)
  add_library(fmi_common OBJECT
    ${FMI_LAYER_DIR}/fmu_core.c
    ${FMI_LAYER_DIR}/vartable.c
    ${FMI_LAYER_DIR}/log.c
    ${FMI_LAYER_DIR}/model_description.c)
  target_include_directories(fmi_common PUBLIC ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
  foreach(v 2 3)
    add_library(fmi${v}_layer OBJECT ${FMI_LAYER_DIR}/fmi${v}_functions.c)
    target_include_directories(fmi${v}_layer PUBLIC ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
  endforeach()
endif()
set(FMI2_LAYER_OBJECTS $<TARGET_OBJECTS:fmi2_layer> $<TARGET_OBJECTS:fmi_common>)
set(FMI3_LAYER_OBJECTS $<TARGET_OBJECTS:fmi3_layer> $<TARGET_OBJECTS:fmi_common>)

# <out>: the binaries/ directory of FMI <version> (2 or 3) for the target platform, e.g. linux64
# and x86_64-linux (win64 and x86_64-windows on 64-bit Windows).
function(fmi_platform_dir version out)
  string(TOLOWER "${CMAKE_SYSTEM_PROCESSOR}" cpu)
  if(cpu MATCHES "^(x86_64|amd64)$")
    set(arch x86_64)
  elseif(cpu MATCHES "^(aarch64|arm64)$")
    set(arch aarch64)
  elseif(cpu MATCHES "^(i.86|x86)$")
    set(arch x86)
  else()
    message(FATAL_ERROR "no FMI platform name for processor '${CMAKE_SYSTEM_PROCESSOR}'")
  endif()
  if(CMAKE_SYSTEM_NAME STREQUAL "Windows")
    set(os2 win)
    set(os3 windows)
  elseif(CMAKE_SYSTEM_NAME STREQUAL "Darwin")
    set(os2 darwin)
    set(os3 darwin)
  else()
    set(os2 linux)
    set(os3 linux)
  endif()
  if(version EQUAL 2)
    if(CMAKE_SIZEOF_VOID_P EQUAL 8)
      set(${out} ${os2}64 PARENT_SCOPE)
    else()
      set(${out} ${os2}32 PARENT_SCOPE)
    endif()
  else()
    set(${out} ${arch}-${os3} PARENT_SCOPE)
  endif()
endfunction()

# Called by add_fmu (reads its F_* arguments): the FMI <version> (2 or 3) variant of the model,
# shared library <target><suffix> from the model objects and that version's layer, and the target
# <target><suffix>_fmu that packages it as <id><suffix>.fmu.
function(_fmu_variant target version suffix)
  set(lib ${target}${suffix})
  set(fmu ${FMU_OUTPUT_DIR}/${F_IDENTIFIER}${suffix}.fmu)
  set(stage ${CMAKE_BINARY_DIR}/fmu_stage${suffix}/${F_IDENTIFIER})
  add_library(${lib} SHARED $<TARGET_OBJECTS:${target}_obj> ${FMI${version}_LAYER_OBJECTS})
  set_target_properties(${lib} PROPERTIES OUTPUT_NAME ${F_IDENTIFIER} PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmu_binaries${suffix})
  # Static SUNDIALS and core, all hidden: only the fmi2* / fmi3* functions are exported.
  target_link_libraries(${lib} PRIVATE ${F_LIBRARIES} m)
  target_link_options(${lib} PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)

  fmi_platform_dir(${version} platform)
  if(version EQUAL 2)
    set(mdgen_args "")
    set(what "")
  else()
    set(mdgen_args --fmi${version})
    set(what " (FMI ${version}.0)")
  endif()
  set(copy_resources "")
  foreach(r ${F_RESOURCES})
    list(APPEND copy_resources COMMAND ${CMAKE_COMMAND} -E copy ${r} ${stage}/resources/)
  endforeach()
  add_custom_command(OUTPUT ${fmu}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/binaries/${platform} ${stage}/resources
            ${FMU_OUTPUT_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${lib}> ${stage}/binaries/${platform}/
    COMMAND ${CMAKE_COMMAND} -E copy ${F_ROBOT_URDF} ${stage}/resources/robot.urdf
    ${copy_resources}
    COMMAND $<TARGET_FILE:${target}_mdgen> ${mdgen_args} ${stage}/resources
            ${stage}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E rm -f ${fmu}
    COMMAND ${CMAKE_COMMAND} -E chdir ${stage} ${CMAKE_COMMAND} -E tar cf ${fmu} --format=zip
            modelDescription.xml binaries resources
    DEPENDS ${lib} ${target}_mdgen ${F_ROBOT_URDF} ${F_RESOURCES}
    COMMENT "Packaging ${F_IDENTIFIER}${suffix}.fmu${what}"
    VERBATIM)
  add_custom_target(${lib}_fmu ALL DEPENDS ${fmu})
endfunction()

function(add_fmu target)
  cmake_parse_arguments(F "" "IDENTIFIER;ROBOT_URDF" "SOURCES;LIBRARIES;INCLUDES;RESOURCES" ${ARGN})
  add_library(${target}_obj OBJECT ${F_SOURCES})
  target_include_directories(${target}_obj PRIVATE ${F_INCLUDES} ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
  target_link_libraries(${target}_obj PRIVATE ${F_LIBRARIES})

  add_executable(${target}_mdgen ${FMI_LAYER_DIR}/mdgen_main.c $<TARGET_OBJECTS:${target}_obj>
                 $<TARGET_OBJECTS:fmi_common>)
  target_include_directories(${target}_mdgen PRIVATE ${FMI_LAYER_DIR} ${FMI_HEADERS_DIR})
  target_link_libraries(${target}_mdgen PRIVATE ${F_LIBRARIES} m)

  _fmu_variant(${target} 2 "")
  _fmu_variant(${target} 3 _fmi3)
endfunction()
