/* log.c -- logging and memory through the importer's callbacks (FMI 2.0 or 3.0 logger; FMI 3.0
 * has no memory callbacks, so its instances use calloc/free). */
#include <stdio.h>
#include <stdlib.h>

#include "fmu.h"

void fmu_log(fmu_instance *inst, fmi2Status status, unsigned category, const char *fmt, ...) {
  char msg[1024];
  const char *cat = "logEvents";
  va_list ap;
  if (!inst) return;
  if (category & FMU_LOG_STATUS_ERROR) cat = "logStatusError";
  else if (category & FMU_LOG_STATUS_WARNING) cat = "logStatusWarning";
  else if (category & FMU_LOG_CALLS) cat = "logCalls";
  else if (category >= FMU_LOG_MODEL0) {
    int bit = 0;
    unsigned c = category / FMU_LOG_MODEL0;
    while (c > 1u) { c >>= 1; ++bit; }
    if (bit < 4 && inst->def->log_categories_extra[bit]) cat = inst->def->log_categories_extra[bit];
  }
  /* Errors and warnings are always reported; other categories only when enabled. */
  if (status < fmi2Warning && !(inst->logging_on && (inst->log_mask & category))) return;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  if (inst->fmi_version == 3 && !inst->standalone) {
    /* FMI 3.0: logMessage has no format and no instance name; NULL means no logging. */
    if (inst->log3) inst->log3(inst->env3, (fmi3Status)status, cat, msg);
    return;
  }
  if (inst->standalone || !inst->cb.logger) {
    fprintf(stderr, "[%s] %s: %s\n", cat, inst->instance_name ? inst->instance_name : "", msg);
    return;
  }
  /* The message is an argument of "%s": a '%' in it can never be taken as a conversion. */
  inst->cb.logger(inst->cb.componentEnvironment, inst->instance_name ? inst->instance_name : "",
                  status, cat, "%s", msg);
}

void *fmu_calloc(fmu_instance *inst, size_t n, size_t size) {
  if (inst->standalone || !inst->cb.allocateMemory) return calloc(n, size);
  return inst->cb.allocateMemory(n, size);
}

void fmu_free(fmu_instance *inst, void *p) {
  if (!p) return;
  if (inst->standalone || !inst->cb.freeMemory) {
    free(p);
    return;
  }
  inst->cb.freeMemory(p);
}
