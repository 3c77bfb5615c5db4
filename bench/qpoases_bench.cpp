// qpoases_bench: the same three QPs, hot-started with qpOASES (the paper's solver) through its
// C++ API. usage: qpoases_bench DENSE.bin TICKS n1 m1 n2 m2 n3 m3 OUT_NS.bin
// DENSE.bin: per tick and QP (friction, level 1, level 2): H (n*n, row-major, full), g (n),
// A (m*n, row-major), lbA (m), ubA (m). OUT_NS.bin: per tick 3 int64 ns and 3 int32 nWSR.
#include <qpOASES.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 10) {
    std::fprintf(stderr, "usage: qpoases_bench DENSE.bin TICKS n1 m1 n2 m2 n3 m3 OUT_NS.bin\n");
    return 2;
  }
  const int ticks = std::atoi(argv[2]);
  int n[3], m[3];
  for (int k = 0; k < 3; ++k) {
    n[k] = std::atoi(argv[3 + 2 * k]);
    m[k] = std::atoi(argv[4 + 2 * k]);
  }
  FILE* f = std::fopen(argv[1], "rb");
  FILE* out = std::fopen(argv[9], "wb");
  if (!f || !out) return 3;
  std::vector<std::unique_ptr<qpOASES::SQProblem>> qp;
  for (int k = 0; k < 3; ++k) {
    qp.emplace_back(new qpOASES::SQProblem(n[k], m[k]));
    qpOASES::Options o;
    o.setToMPC();
    o.printLevel = qpOASES::PL_NONE;
    qp[k]->setOptions(o);
  }
  std::vector<double> H, g, A, lb, ub;
  for (int t = 0; t < ticks; ++t) {
    long long ns[3];
    int wsr[3];
    for (int k = 0; k < 3; ++k) {
      H.resize(n[k] * n[k]); g.resize(n[k]); A.resize(m[k] * n[k]); lb.resize(m[k]); ub.resize(m[k]);
      if (std::fread(H.data(), 8, H.size(), f) != H.size() || std::fread(g.data(), 8, g.size(), f) != g.size() ||
          std::fread(A.data(), 8, A.size(), f) != A.size() || std::fread(lb.data(), 8, lb.size(), f) != lb.size() ||
          std::fread(ub.data(), 8, ub.size(), f) != ub.size())
        return 4;
      qpOASES::int_t nwsr = 1000;
      auto t0 = std::chrono::steady_clock::now();
      if (t == 0)
        qp[k]->init(H.data(), g.data(), A.data(), nullptr, nullptr, lb.data(), ub.data(), nwsr);
      else
        qp[k]->hotstart(H.data(), g.data(), A.data(), nullptr, nullptr, lb.data(), ub.data(), nwsr);
      ns[k] = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
      wsr[k] = (int)nwsr;
    }
    std::fwrite(ns, 8, 3, out);
    std::fwrite(wsr, 4, 3, out);
  }
  std::fclose(f);
  std::fclose(out);
  return 0;
}
