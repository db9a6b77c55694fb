# Controller FMUs. Each controller is a directory with config.h + model.c (see fmu_src/fmi/).
add_subdirectory(common)
