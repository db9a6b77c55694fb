/* test_fmi_plant.c -- FMI behaviour of the plant through its fmi2* entry points (run under
 * ASan/UBSan in CI): call-sequence errors, argument checks, NaN inputs, GUID check, '%' in log
 * text, reset, FMU state round trip, independent instances, 1000 instantiate/free cycles. */
#include <math.h>

#include "fmi_test_harness.h"

static char resource_uri[1200];
static char guid[64];

static fmi2Component make(const char *name) {
  return fmi2Instantiate(name, fmi2CoSimulation, guid, resource_uri, &CB, fmi2False, fmi2False);
}

static void init(fmi2Component c) {
  CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
  CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
}

int main(int argc, char **argv) {
  fmi2Component c, c2;
  fmu_instance *inst;
  int vr_tau1, vr_q1, vr_link, vr_grasp, vr_rtol;
  fmi2ValueReference vr;
  double x, y, nan = NAN;
  int k;
  if (argc != 2) {
    fprintf(stderr, "usage: %s RESOURCE_DIR\n", argv[0]);
    return 2;
  }
  snprintf(resource_uri, sizeof resource_uri, "file://%s", argv[1]);
  {
    fmu_instance *s = fmu_instantiate_standalone(&FMU_MODEL, argv[1]);
    CHECK(s != NULL);
    if (!s) return 1;
    memcpy(guid, s->guid, sizeof guid);
    fmu_free_standalone(s);
  }

  /* GUID and argument checks at instantiation */
  CHECK(fmi2Instantiate("p", fmi2CoSimulation, "{wrong}", resource_uri, &CB, 0, 0) == NULL);
  CHECK(strstr(last_msg, "GUID mismatch") != NULL);
  CHECK(fmi2Instantiate("p", fmi2ModelExchange, guid, resource_uri, &CB, 0, 0) == NULL);
  CHECK(fmi2Instantiate("", fmi2CoSimulation, guid, resource_uri, &CB, 0, 0) == NULL);
  CHECK(fmi2Instantiate("p", fmi2CoSimulation, guid, "http://x/", &CB, 0, 0) == NULL);
  CHECK(fmi2Instantiate("p", fmi2CoSimulation, guid, "file:///nonexistent/dir/", &CB, 0, 0) == NULL);

  c = make("plant");
  CHECK(c != NULL);
  if (!c) return 1;
  inst = (fmu_instance *)c;
  vr_tau1 = (int)vr_of(c, "tau[1]");
  vr_q1 = (int)vr_of(c, "q[1]");
  vr_link = (int)vr_of(c, "hand1.link");
  vr_grasp = (int)vr_of(c, "grasp");
  vr_rtol = (int)vr_of(c, "solver.rtol");
  CHECK(vr_tau1 >= 0 && vr_q1 >= 0 && vr_link >= 0 && vr_grasp >= 0 && vr_rtol >= 0);

  /* call sequence */
  CHECK(fmi2DoStep(c, 0.0, 1e-3, fmi2True) == fmi2Error);           /* before initialisation */
  CHECK(strstr(last_msg, "not allowed in state Instantiated") != NULL);
  CHECK(fmi2ExitInitializationMode(c) == fmi2Error);
  CHECK(fmi2Terminate(c) == fmi2Error);
  /* a '%' in a logged text is printed, never interpreted */
  {
    const char *bad = "no%s%n%x_link";
    vr = (fmi2ValueReference)vr_link;
    CHECK(fmi2SetString(c, &vr, 1, &bad) == fmi2OK);
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2Error);
    CHECK(strstr(last_msg, "no%s%n%x_link") != NULL);
    CHECK(fmi2Reset(c) == fmi2OK);
  }
  /* set checks: outputs, NaN, wrong type, unknown vr are rejected and change nothing */
  vr = (fmi2ValueReference)vr_q1;
  x = 1.0;
  CHECK(fmi2SetReal(c, &vr, 1, &x) == fmi2Error);
  {
    fmi2ValueReference two[2] = {(fmi2ValueReference)vr_tau1, (fmi2ValueReference)vr_tau1 + 1};
    double vals[2] = {0.5, nan};
    CHECK(fmi2SetReal(c, two, 2, vals) == fmi2Error);
    CHECK(inst->vt.vars[vr_tau1].offset > 0);
    memcpy(&y, (char *)inst->data + inst->vt.vars[vr_tau1].offset, sizeof y);
    CHECK(y == 0.0); /* all-or-nothing */
  }
  vr = (fmi2ValueReference)vr_grasp;
  CHECK(fmi2SetReal(c, &vr, 1, &x) == fmi2Error);
  vr = 100000u;
  CHECK(fmi2SetReal(c, &vr, 1, &x) == fmi2Error);
  CHECK(fmi2GetReal(c, &vr, 1, &x) == fmi2Error);

  /* a NULL log category is an error, not a crash */
  {
    const char *cats[1] = {NULL};
    CHECK(fmi2SetDebugLogging(c, fmi2True, 1, cats) == fmi2Error);
    CHECK(strstr(last_msg, "is NULL") != NULL);
  }
  /* in Initialization Mode the outputs follow the parameters */
  CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
  CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
  {
    fmi2ValueReference qv[2] = {vr_of(c, "base.quat[1]"), vr_of(c, "hand1.r[1]")};
    double out[2] = {0, 0};
    CHECK(fmi2GetReal(c, qv, 2, out) == fmi2OK);
    CHECK(out[0] == 1.0);
    CHECK(out[1] > 1.2 && out[1] < 1.4);
  }
  CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
  /* fixed parameters cannot change after initialisation */
  vr = (fmi2ValueReference)vr_rtol;
  x = 1e-6;
  CHECK(fmi2SetReal(c, &vr, 1, &x) == fmi2Error);
  CHECK(fmi2DoStep(c, 0.5, 1e-3, fmi2True) == fmi2Error); /* wrong communication point */
  CHECK(fmi2DoStep(c, 0.0, -1e-3, fmi2True) == fmi2Error);
  CHECK(fmi2DoStep(c, 0.0, 1e-3, fmi2True) == fmi2OK);

  /* FMU state: get, step, set back, step again -> identical */
  {
    fmi2FMUstate s = NULL, s2 = NULL;
    double a[2], b[2];
    fmi2ValueReference q2[2] = {(fmi2ValueReference)vr_q1, (fmi2ValueReference)vr_q1 + 1};
    size_t size = 0;
    fmi2Byte *bytes;
    double tau = 0.05;
    vr = (fmi2ValueReference)vr_tau1;
    CHECK(fmi2SetReal(c, &vr, 1, &tau) == fmi2OK);
    CHECK(fmi2GetFMUstate(c, &s) == fmi2OK);
    for (k = 0; k < 20; ++k) CHECK(fmi2DoStep(c, 1e-3 + k * 1e-3, 1e-3, fmi2False) == fmi2OK);
    CHECK(fmi2GetReal(c, q2, 2, a) == fmi2OK);
    CHECK(fmi2SetFMUstate(c, s) == fmi2OK);
    for (k = 0; k < 20; ++k) CHECK(fmi2DoStep(c, 1e-3 + k * 1e-3, 1e-3, fmi2False) == fmi2OK);
    CHECK(fmi2GetReal(c, q2, 2, b) == fmi2OK);
    CHECK(memcmp(a, b, sizeof a) == 0);
    CHECK(a[0] != 0.0);
    CHECK(fmi2SerializedFMUstateSize(c, s, &size) == fmi2OK);
    bytes = (fmi2Byte *)malloc(size);
    CHECK(fmi2SerializeFMUstate(c, s, bytes, size) == fmi2OK);
    CHECK(fmi2DeSerializeFMUstate(c, bytes, size - 1, &s2) == fmi2Error);
    bytes[0] ^= 1;
    CHECK(fmi2DeSerializeFMUstate(c, bytes, size, &s2) == fmi2Error);
    bytes[0] ^= 1;
    s2 = (fmi2FMUstate)&size; /* an output argument: its old value must not be freed */
    CHECK(fmi2DeSerializeFMUstate(c, bytes, size, &s2) == fmi2OK);
    CHECK(s2 != (fmi2FMUstate)&size);
    CHECK(fmi2SetFMUstate(c, s2) == fmi2OK);
    for (k = 0; k < 20; ++k) CHECK(fmi2DoStep(c, 1e-3 + k * 1e-3, 1e-3, fmi2False) == fmi2OK);
    CHECK(fmi2GetReal(c, q2, 2, b) == fmi2OK);
    CHECK(memcmp(a, b, sizeof a) == 0);
    free(bytes);
    CHECK(fmi2FreeFMUstate(c, &s) == fmi2OK);
    CHECK(fmi2FreeFMUstate(c, &s2) == fmi2OK);
    CHECK(s == NULL && s2 == NULL);
  }

  /* a second instance is independent */
  c2 = make("plant2");
  CHECK(c2 != NULL);
  if (c2) {
    double q_a, q_b;
    init(c2);
    vr = (fmi2ValueReference)vr_q1;
    CHECK(fmi2DoStep(c2, 0.0, 1e-3, fmi2True) == fmi2OK);
    CHECK(fmi2GetReal(c2, &vr, 1, &q_b) == fmi2OK);
    CHECK(fmi2GetReal(c, &vr, 1, &q_a) == fmi2OK);
    CHECK(q_a != q_b);
    fmi2FreeInstance(c2);
  }

  /* a non-finite input reaching the step ends it with an error */
  vr = (fmi2ValueReference)vr_tau1;
  ((double *)((char *)inst->data + inst->vt.vars[vr_tau1].offset))[0] = nan;
  CHECK(fmi2DoStep(c, inst->time, 1e-3, fmi2True) == fmi2Error);
  CHECK(strstr(last_msg, "tau[1] is not finite") != NULL);
  CHECK(fmi2DoStep(c, inst->time, 1e-3, fmi2True) == fmi2Error); /* Error state */
  CHECK(fmi2Reset(c) == fmi2OK);
  init(c);
  CHECK(fmi2DoStep(c, 0.0, 1e-3, fmi2True) == fmi2OK);
  CHECK(fmi2Terminate(c) == fmi2OK);
  CHECK(fmi2DoStep(c, 1e-3, 1e-3, fmi2True) == fmi2Error);
  fmi2FreeInstance(c);

  /* a stop time is enforced when defined; a CVODE failure ends the step with a message */
  c = make("plant3");
  CHECK(c != NULL);
  if (c) {
    double max_step = 1e-12;
    fmi2ValueReference vms = vr_of(c, "solver.maxStep");
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 2e-3) == fmi2OK);
    CHECK(fmi2SetReal(c, &vms, 1, &max_step) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) == fmi2OK);
    CHECK(fmi2DoStep(c, 0.0, 3e-3, fmi2True) == fmi2Error);
    CHECK(strstr(last_msg, "beyond the stop time") != NULL);
    CHECK(fmi2DoStep(c, 0.0, 1e-3, fmi2True) == fmi2Error);
    CHECK(strstr(last_msg, "CVODE failed") != NULL);
    fmi2FreeInstance(c);
  }

  /* 1000 instantiate/free cycles (LeakSanitizer reports any leak at exit) */
  for (k = 0; k < 1000; ++k) {
    fmi2Component t = make("cycle");
    if (!t) { CHECK(t != NULL); break; }
    if (k % 100 == 0) init(t);
    fmi2FreeInstance(t);
  }

  if (failures) fprintf(stderr, "%d check(s) failed\n", failures);
  else printf("test_fmi_plant: all checks passed (%d errors logged as expected)\n", n_errors_logged);
  return failures ? 1 : 0;
}
