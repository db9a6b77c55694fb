/* mdgen_main.c -- fmu_mdgen: build a model's variable table from its resources and write its
 * modelDescription.xml (with the derived GUID / instantiationToken).
 * Usage: fmu_mdgen [--fmi3] RESOURCE_DIR OUTPUT_XML   (--fmi3: the FMI 3.0 description) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu.h"

int main(int argc, char **argv) {
  fmu_instance *inst;
  size_t n;
  char *buf;
  FILE *f;
  int fmi3 = argc == 4 && strcmp(argv[1], "--fmi3") == 0;
  char token[64];
  if (argc != 3 && !fmi3) {
    fprintf(stderr, "usage: %s [--fmi3] RESOURCE_DIR OUTPUT_XML\n", argv[0]);
    return 2;
  }
  if (fmi3) ++argv;
  inst = fmu_instantiate_standalone(&FMU_MODEL, argv[1]);
  if (!inst) {
    fprintf(stderr, "fmu_mdgen: could not build model %s from %s\n", FMU_MODEL.model_identifier,
            argv[1]);
    return 1;
  }
  if (fmi3) {
    fmu_derive_guid3(inst, token);
    n = fmu_write_model_description3(inst, token, NULL, 0);
  } else {
    memcpy(token, inst->guid, sizeof token);
    n = fmu_write_model_description(inst, NULL, NULL, 0);
  }
  buf = (char *)malloc(n + 1);
  if (!buf) return 1;
  if (fmi3)
    fmu_write_model_description3(inst, token, buf, n + 1);
  else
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
  printf("%s: %d variables, %s %s\n", argv[2], inst->vt.nvars,
         fmi3 ? "instantiationToken" : "guid", token);
  free(buf);
  fmu_free_standalone(inst);
  return 0;
}
