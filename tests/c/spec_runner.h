/* One generated controller behind plain functions, so that one program can drive controllers of
   several specs: spec_runner.c is compiled once per spec, with that spec's generated folder on
   the include path and -DSPEC_RUNNER=<the name of its SpecRunner>; each translation unit sees
   one spec's ctl.h (its CTL_ sizes), the symbols it calls carry that spec's name. */
#ifndef SPEC_RUNNER_H
#define SPEC_RUNNER_H

typedef struct {
  const char* spec_name;
  int n_inputs;                                   /* doubles per input row: t, q, dq, tau, wrench */
  int n_outputs;                                  /* doubles a step writes: y, status */
  int (*open)(void);                              /* ctl_init with the default parameters */
  int (*step)(const double* row, double* result); /* one ctl_step; its status */
  void (*close)(void);                            /* ctl_release */
} SpecRunner;

#endif /* SPEC_RUNNER_H */
