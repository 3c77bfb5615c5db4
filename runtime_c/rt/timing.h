/*
 * timing.h: fixed-size histograms of the loop's timing (1 us bins) and their JSON.
 * rt_hist_add is the only call made in the loop: no allocation, no printing.
 */
#ifndef RT_TIMING_H
#define RT_TIMING_H

#include <stdint.h>
#include <stdio.h>
#include <time.h>

#define RT_HIST_BINS 5000 /* 0 .. 4999 us, then an overflow bin */

typedef struct {
  unsigned long long bins[RT_HIST_BINS];
  unsigned long long overflow, count;
  int64_t min_ns, max_ns;
  double sum_ns;
} RtHist;

void rt_hist_init(RtHist* h);
void rt_hist_add(RtHist* h, int64_t ns);
/* Adds `from`'s samples to `into` (the soak merges its runs' histograms with it, sim/soak.py). */
void rt_hist_merge(RtHist* into, const RtHist* from);
/* sizeof(RtHist): a caller's mirror of the struct checks its size against it. */
unsigned long rt_hist_size(void);
/* The q-quantile (0..1) [us], to the 1 us bin (an overflowed quantile reports max). */
double rt_hist_quantile_us(const RtHist* h, double q);
/* {"count":..,"min_us":..,"mean_us":..,"p50_us":..,"p90_us":..,"p99_us":..,"p999_us":..,"max_us":..,
    "overflow":..,"histogram_us":[[bin, count], ...]} (non-empty bins only). */
void rt_hist_json(const RtHist* h, FILE* f);
/* One line: "min 12.0  p50 14.0  p99 30.0  p99.9 55.0  max 80.2 us (n = 60000)". */
void rt_hist_line(const RtHist* h, FILE* f);

int64_t rt_now_ns(void); /* CLOCK_MONOTONIC [ns] */
void rt_ns_to_timespec(int64_t ns, struct timespec* ts);

#endif /* RT_TIMING_H */
