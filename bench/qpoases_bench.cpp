// qpoases_bench: the same three QPs, hot-started with qpOASES (the paper's solver) through its
// C++ API. usage: qpoases_bench DENSE.bin TICKS PASSES n1 m1 n2 m2 n3 m3 OUT_NS.bin
// DENSE.bin: per tick and QP (friction, level 1, level 2): H (n*n, row-major, full), g (n),
// A (m*n, row-major), lbA (m), ubA (m); read into memory first, then solved PASSES times in
// order (as bench_ctl cycles the same ticks), hot-starting from the previous tick throughout.
// OUT_NS.bin: per tick solved, 3 int64 ns and 3 int32 nWSR.
#include <qpOASES.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 11) {
    std::fprintf(stderr, "usage: qpoases_bench DENSE.bin TICKS PASSES n1 m1 n2 m2 n3 m3 OUT_NS.bin\n");
    return 2;
  }
  const int ticks = std::atoi(argv[2]), passes = std::atoi(argv[3]);
  int n[3], m[3];
  for (int k = 0; k < 3; ++k) {
    n[k] = std::atoi(argv[4 + 2 * k]);
    m[k] = std::atoi(argv[5 + 2 * k]);
  }
  FILE* f = std::fopen(argv[1], "rb");
  FILE* out = std::fopen(argv[10], "wb");
  if (!f || !out) return 3;
  std::vector<std::unique_ptr<qpOASES::SQProblem>> qp;
  for (int k = 0; k < 3; ++k) {
    qp.emplace_back(new qpOASES::SQProblem(n[k], m[k]));
    qpOASES::Options o;
    o.setToMPC();
    o.printLevel = qpOASES::PL_NONE;
    qp[k]->setOptions(o);
  }
  // every tick's data in memory: H, g, A, lbA, ubA of the three QPs, back to back
  size_t per_tick = 0;
  for (int k = 0; k < 3; ++k) per_tick += (size_t)(n[k] * n[k] + n[k] + m[k] * n[k] + 2 * m[k]);
  std::vector<double> data(per_tick * (size_t)ticks);
  if (std::fread(data.data(), 8, data.size(), f) != data.size()) return 4;
  for (int pass = 0; pass < passes; ++pass) {
    for (int t = 0; t < ticks; ++t) {
      long long ns[3];
      int wsr[3];
      double* p = data.data() + per_tick * (size_t)t;
      for (int k = 0; k < 3; ++k) {
        double *H = p, *g = H + n[k] * n[k], *A = g + n[k], *lb = A + m[k] * n[k], *ub = lb + m[k];
        p = ub + m[k];
        qpOASES::int_t nwsr = 1000;
        auto t0 = std::chrono::steady_clock::now();
        if (pass == 0 && t == 0)
          qp[k]->init(H, g, A, nullptr, nullptr, lb, ub, nwsr);
        else
          qp[k]->hotstart(H, g, A, nullptr, nullptr, lb, ub, nwsr);
        ns[k] = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
        wsr[k] = (int)nwsr;
      }
      std::fwrite(ns, 8, 3, out);
      std::fwrite(wsr, 4, 3, out);
    }
  }
  std::fclose(f);
  std::fclose(out);
  return 0;
}
