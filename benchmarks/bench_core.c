/* bench_core.c -- time per call of the core's dynamics on the reference robot.
 *   bench_core [urdf [iterations]]
 * Prints one line per function: "<name> <ns per call> ns/call" (best of 7 repetitions). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "rbd.h"

static rbd_model g_model;
static rbd_data g_data;
static double g_M[RBD_MAX_NV * RBD_MAX_NV];
static volatile double g_sink;

static double now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

enum { B_FK_ABA, B_ABA, B_FK, B_FK_VEL, B_CRBA, B_RNEA, B_COUNT };
static const char *const k_names[B_COUNT] = {"rbd_fk+rbd_aba", "rbd_aba", "rbd_fk", "rbd_fk_vel", "rbd_crba",
                                             "rbd_rnea"};

int main(int argc, char **argv) {
  const char *path = argc > 1 ? argv[1] : RBD_BENCH_URDF;
  const long iters = argc > 2 ? atol(argv[2]) : 100000;
  char err[512];
  double r0[3] = {0.1, -0.2, 0.3}, quat[4] = {0.9, 0.1, -0.3, 0.2}, phi[RBD_MAX_DOF];
  double u[RBD_MAX_NV], Q[RBD_MAX_NV], udot[RBD_MAX_NV];
  int k, b, rep;
  if (rbd_model_load_urdf(&g_model, path, err, sizeof err) != 0) {
    fprintf(stderr, "bench_core: %s\n", err);
    return 1;
  }
  for (k = 0; k < g_model.ndof; ++k) phi[k] = 0.3 * (k % 5) - 0.6;
  for (k = 0; k < g_model.nv; ++k) {
    u[k] = 0.1 * ((k * 7) % 11) - 0.5;
    Q[k] = k < 6 ? 0.0 : 5.0 * ((k % 3) - 1.0);
  }
  printf("model %s: %d bodies, nv %d, %ld iterations\n", g_model.name, g_model.nbodies, g_model.nv, iters);
  rbd_fk(&g_model, &g_data, r0, quat, phi);
  {
    /* warm up (CPU frequency, caches) for about as long as one measurement */
    long i;
    for (i = 0; i < iters; ++i) {
      rbd_fk(&g_model, &g_data, r0, quat, phi);
      rbd_aba(&g_model, &g_data, u, Q, udot);
      g_sink += udot[6];
    }
  }
  for (b = 0; b < B_COUNT; ++b) {
    double best = 1e300;
    for (rep = 0; rep < 7; ++rep) {
      long i;
      double t0 = now_ns(), dt;
      for (i = 0; i < iters; ++i) {
        switch (b) {
          case B_FK_ABA:
            phi[0] += 1e-9;
            rbd_fk(&g_model, &g_data, r0, quat, phi);
            rbd_aba(&g_model, &g_data, u, Q, udot);
            g_sink += udot[6];
            break;
          case B_ABA:
            u[6] += 1e-9;
            rbd_aba(&g_model, &g_data, u, Q, udot);
            g_sink += udot[6];
            break;
          case B_FK:
            phi[0] += 1e-9;
            rbd_fk(&g_model, &g_data, r0, quat, phi);
            g_sink += g_data.p[6][0];
            break;
          case B_FK_VEL:
            u[6] += 1e-9;
            rbd_fk_vel(&g_model, &g_data, u);
            g_sink += g_data.v_com[6][0];
            break;
          case B_CRBA:
            rbd_crba(&g_model, &g_data, g_M);
            g_sink += g_M[7];
            break;
          default:
            u[6] += 1e-9;
            rbd_rnea(&g_model, &g_data, u, NULL, udot);
            g_sink += udot[6];
            break;
        }
      }
      dt = (now_ns() - t0) / (double)iters;
      if (dt < best) best = dt;
    }
    printf("%-16s %8.1f ns/call\n", k_names[b], best);
  }
  return 0;
}
