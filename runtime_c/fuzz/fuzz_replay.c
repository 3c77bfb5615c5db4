/* fuzz_replay.c: the ctl_step harness (fuzz_ctl_step.c) without libFuzzer, run once on each file
   named on the command line (its corpus), built with the plain compiler against a plain
   libctl.a (make replay): make bench counts the instructions of every ctl_step the corpus makes
   under callgrind (--toggle-collect=walkerx_ctl_step, the spec's ctl_step: the harness's decoding
   and checks are not counted)
   and tests/test_bounded_tick.py reads the ticks it prints with FUZZ_VERBOSE=1.
   usage: fuzz_ctl_step_replay FILE... */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerInitialize(int* argc, char*** argv);
int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char** argv) {
  static uint8_t data[1 << 16];
  int k;
  LLVMFuzzerInitialize(&argc, &argv);
  for (k = 1; k < argc; ++k) {
    FILE* f = fopen(argv[k], "rb");
    size_t size;
    if (!f) return 3;
    size = fread(data, 1, sizeof(data), f);
    fclose(f);
    LLVMFuzzerTestOneInput(data, size);
  }
  printf("replayed %d inputs\n", argc - 1);
  return 0;
}
