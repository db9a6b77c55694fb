/* mdgen_main.c -- fmu_mdgen: build a model's variable table from its resources and write its
 * modelDescription.xml (with the derived GUID). Usage: fmu_mdgen RESOURCE_DIR OUTPUT_XML */
#include <stdio.h>
#include <stdlib.h>

#include "fmu.h"

int main(int argc, char **argv) {
  fmu_instance *inst;
  size_t n;
  char *buf;
  FILE *f;
  if (argc != 3) {
    fprintf(stderr, "usage: %s RESOURCE_DIR OUTPUT_XML\n", argv[0]);
    return 2;
  }
  inst = fmu_instantiate_standalone(&FMU_MODEL, argv[1]);
  if (!inst) {
    fprintf(stderr, "fmu_mdgen: could not build model %s from %s\n", FMU_MODEL.model_identifier,
            argv[1]);
    return 1;
  }
  n = fmu_write_model_description(inst, NULL, NULL, 0);
  buf = (char *)malloc(n + 1);
  if (!buf) return 1;
  fmu_write_model_description(inst, NULL, buf, n + 1);
  f = fopen(argv[2], "wb");
  if (!f || fwrite(buf, 1, n, f) != n) {
    fprintf(stderr, "fmu_mdgen: cannot write %s\n", argv[2]);
    if (f) fclose(f);
    free(buf);
    fmu_free_standalone(inst);
    return 1;
  }
  fclose(f);
  printf("%s: %d variables, guid %s\n", argv[2], inst->vt.nvars, inst->guid);
  free(buf);
  fmu_free_standalone(inst);
  return 0;
}
