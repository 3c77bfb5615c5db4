/*
 * timing.c: histograms (see timing.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "timing.h"

#include <string.h>

void rt_hist_init(RtHist* h) {
  memset(h, 0, sizeof(*h));
  h->min_ns = INT64_MAX;
  h->max_ns = INT64_MIN;
}

void rt_hist_add(RtHist* h, int64_t ns) {
  int64_t us = ns / 1000;
  if (ns < 0) us = 0;
  if (us < RT_HIST_BINS) h->bins[us]++;
  else h->overflow++;
  h->count++;
  h->sum_ns += (double)ns;
  if (ns < h->min_ns) h->min_ns = ns;
  if (ns > h->max_ns) h->max_ns = ns;
}

void rt_hist_merge(RtHist* into, const RtHist* from) {
  int k;
  for (k = 0; k < RT_HIST_BINS; ++k) into->bins[k] += from->bins[k];
  into->overflow += from->overflow;
  into->count += from->count;
  into->sum_ns += from->sum_ns;
  if (from->count && from->min_ns < into->min_ns) into->min_ns = from->min_ns;
  if (from->count && from->max_ns > into->max_ns) into->max_ns = from->max_ns;
}

unsigned long rt_hist_size(void) { return (unsigned long)sizeof(RtHist); }

double rt_hist_quantile_us(const RtHist* h, double q) {
  unsigned long long need, seen = 0;
  int k;
  if (h->count == 0) return 0.0;
  need = (unsigned long long)(q * (double)h->count);
  if (need >= h->count) need = h->count - 1;
  for (k = 0; k < RT_HIST_BINS; ++k) {
    seen += h->bins[k];
    if (seen > need) return (double)k;
  }
  return (double)h->max_ns * 1e-3;
}

void rt_hist_json(const RtHist* h, FILE* f) {
  int k, first = 1;
  if (h->count == 0) {
    fprintf(f, "{\"count\": 0}");
    return;
  }
  fprintf(f,
          "{\"count\": %llu, \"min_us\": %.3f, \"mean_us\": %.3f, \"p50_us\": %.0f, \"p90_us\": %.0f, \"p99_us\": %.0f, "
          "\"p999_us\": %.0f, \"max_us\": %.3f, \"overflow\": %llu, \"histogram_us\": [",
          h->count, (double)h->min_ns * 1e-3, h->sum_ns / (double)h->count * 1e-3, rt_hist_quantile_us(h, 0.5),
          rt_hist_quantile_us(h, 0.9), rt_hist_quantile_us(h, 0.99), rt_hist_quantile_us(h, 0.999),
          (double)h->max_ns * 1e-3, h->overflow);
  for (k = 0; k < RT_HIST_BINS; ++k)
    if (h->bins[k]) {
      fprintf(f, "%s[%d, %llu]", first ? "" : ", ", k, h->bins[k]);
      first = 0;
    }
  fprintf(f, "]}");
}

void rt_hist_line(const RtHist* h, FILE* f) {
  if (h->count == 0) {
    fprintf(f, "no samples\n");
    return;
  }
  fprintf(f, "min %.1f  mean %.1f  p50 %.0f  p99 %.0f  p99.9 %.0f  max %.1f us (n = %llu)\n",
          (double)h->min_ns * 1e-3, h->sum_ns / (double)h->count * 1e-3, rt_hist_quantile_us(h, 0.5),
          rt_hist_quantile_us(h, 0.99), rt_hist_quantile_us(h, 0.999), (double)h->max_ns * 1e-3, h->count);
}

int64_t rt_now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

void rt_ns_to_timespec(int64_t ns, struct timespec* ts) {
  ts->tv_sec = (time_t)(ns / 1000000000LL);
  ts->tv_nsec = (long)(ns % 1000000000LL);
}
