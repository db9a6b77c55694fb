# Rigid-body core: a static library linked into every FMU, a shared copy for the Python tests,
# the C unit tests (fmu_src/tests) and the C benchmark (benchmarks/bench_core.c).
set(RBD_CORE_SOURCES
  xml.c
  urdf.c model.c kinematics.c jacobian.c crba.c rnea.c aba.c momentum.c gjm.c linalg.c validate.c)
list(TRANSFORM RBD_CORE_SOURCES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")

# The math in the core never reads errno; this lets sqrt/sin/cos be inlined or merged.
set(RBD_CORE_OPTIONS -fno-math-errno)

add_library(rbd_core STATIC ${RBD_CORE_SOURCES})
target_include_directories(rbd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rbd_core PUBLIC SUNDIALS::generic_static m)
target_compile_options(rbd_core PRIVATE ${RBD_CORE_OPTIONS})
set_target_properties(rbd_core PROPERTIES POSITION_INDEPENDENT_CODE ON C_VISIBILITY_PRESET hidden)

# Shared library for tests/rbd_ctypes.py only: same sources, default visibility, plus accessors.
add_library(rbd_core_testlib SHARED ${RBD_CORE_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/rbd_testlib.c)
target_include_directories(rbd_core_testlib PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rbd_core_testlib PRIVATE SUNDIALS::generic_static m)
target_compile_options(rbd_core_testlib PRIVATE ${RBD_CORE_OPTIONS})
set_target_properties(rbd_core_testlib PROPERTIES
  C_VISIBILITY_PRESET default
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
if(SANITIZE)
  # ctypes loads this into a normal Python: keep the sanitizer runtimes out of it
  target_compile_options(rbd_core_testlib PRIVATE -fno-sanitize=all)
  target_link_options(rbd_core_testlib PRIVATE -fno-sanitize=all)
endif()

# ---- C unit tests (ctest; run under ASan/UBSan with -DSANITIZE=ON) ----------------------------
set(RBD_TEST_DIR ${PROJECT_SOURCE_DIR}/fmu_src/tests)
set(RBD_REFERENCE_URDF ${PROJECT_SOURCE_DIR}/scenarios/dual_arm_space_robot.urdf)
include(${RBD_TEST_DIR}/c_test.cmake)
foreach(t test_xml test_urdf test_urdf_corpus test_validate test_dynamics test_linalg)
  add_c_test(${t} NAME core_${t} SOURCES ${RBD_TEST_DIR}/${t}.c LIBRARIES rbd_core
             DEFINITIONS RBD_TEST_URDF="${RBD_REFERENCE_URDF}")
endforeach()
# The scalar code that targets without SSE2 run (rbd_math.h: RBD_NO_SIMD), under the same test.
add_library(rbd_core_scalar STATIC ${RBD_CORE_SOURCES})
target_include_directories(rbd_core_scalar PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rbd_core_scalar PUBLIC SUNDIALS::generic_static m)
target_compile_options(rbd_core_scalar PRIVATE ${RBD_CORE_OPTIONS})
target_compile_definitions(rbd_core_scalar PUBLIC RBD_NO_SIMD)
add_c_test(test_dynamics_scalar NAME core_test_dynamics_scalar
           SOURCES ${RBD_TEST_DIR}/test_dynamics.c LIBRARIES rbd_core_scalar
           DEFINITIONS RBD_TEST_URDF="${RBD_REFERENCE_URDF}")

# The harness itself: a program with deliberately failing checks, whose report must name the
# failing test, its place and values, run the tests after it and end "1 passed, 2 failed".
add_c_test(test_harness_selftest NAME core_test_harness_selftest
           SOURCES ${RBD_TEST_DIR}/test_harness_selftest.c
           CHECK_SCRIPT ${RBD_TEST_DIR}/check_harness_selftest.cmake)

# ---- C benchmark --------------------------------------------------------------------------------
add_executable(bench_core ${PROJECT_SOURCE_DIR}/benchmarks/bench_core.c)
target_link_libraries(bench_core PRIVATE rbd_core)
target_compile_definitions(bench_core PRIVATE RBD_BENCH_URDF="${RBD_REFERENCE_URDF}")
set_target_properties(bench_core PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
