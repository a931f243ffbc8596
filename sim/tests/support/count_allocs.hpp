// Counts heap allocations (global operator new replaced): include in one file per test program.
#pragma once

#include <cstdlib>
#include <new>

// Allocations since the program started; tests compare it before and after the work.
static long g_allocs = 0;

void* operator new(std::size_t n) {
  ++g_allocs;
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
