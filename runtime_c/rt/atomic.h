/* atomic.h: release/acquire loads and stores for the two threads (the loop and the logger). */
#ifndef RT_ATOMIC_H
#define RT_ATOMIC_H

#if defined(__GNUC__) || defined(__clang__)
#define RT_STORE_RELEASE(p, v) __atomic_store_n((p), (v), __ATOMIC_RELEASE)
#define RT_LOAD_ACQUIRE(p) __atomic_load_n((p), __ATOMIC_ACQUIRE)
#else
#error "rt/atomic.h: needs GCC or Clang atomic builtins (or a C11 <stdatomic.h> port)"
#endif

#endif /* RT_ATOMIC_H */
