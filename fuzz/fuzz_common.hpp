// Helpers of the fuzz targets.
#pragma once

#include <cstdio>
#include <cstdlib>

/// A broken invariant in a fuzz target: print it and abort (libFuzzer reports a crash and saves
/// the input).
#define POM_FUZZ_CHECK(cond)                                                                 \
  do {                                                                                       \
    if (!(cond)) {                                                                           \
      std::fprintf(stderr, "%s:%d: fuzz invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                          \
    }                                                                                        \
  } while (0)
