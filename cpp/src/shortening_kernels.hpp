// The dense kernels of the factored stiffening terms (docs/theory.md §8.9,
// shortening_terms.hpp): matrix–vector products, sums of products down columns and
// the gram of the shortening coordinates, one implementation for every scalar type S
// (the tape and the double pass must run the same operations in the same order),
// written so that the double instantiation vectorises. Internal header.
#pragma once

#include <cstddef>

namespace flexarm::detail {

// Columns of at least this many rows are swept twelve at a time by gemv (fewer: eight
// or four; the short columns of 1–7 rows would not fill the vector registers).
constexpr int gemv_twelve_min_rows = 8;

// Σ_j a_j x_j over m entries (a: double or S).
template <class A, class S>
inline S sum_products(const A* a, const S* x, int m) {
  S v = S(0.0);
  for (int j = 0; j < m; ++j) v += a[j] * x[j];
  return v;
}

// out = x_j x_k for the pairs j <= k row by row (LinkModes::pair_first), the
// off-diagonal ones doubled as x_j (2 x_k) (the same value as 2 (x_j x_k): the factor
// two is exact); twice: m entries of scratch (2x). Unaliased arrays, each row in
// pairs of entries, which the double instantiation computes as vectors of two.
template <class S>
void packed_pair_products(const S* __restrict x, int m, S* __restrict twice, S* __restrict out) {
  for (int k = 0; k < m; ++k) twice[k] = 2.0 * x[k];
  for (int j = 0; j < m; ++j) {
    const S xj = x[j];
    out[0] = xj * xj;
    int k = j + 1;
    for (; k + 2 <= m; k += 2) {  // in pairs (short rows: a vector loop's set-up would cost more)
      out[k - j] = xj * twice[k];
      out[k - j + 1] = xj * twice[k + 1];
    }
    if (k < m) out[k - j] = xj * twice[k];
    out += m - j;
  }
}

// out = −x (n entries).
template <class S>
void negated(const S* __restrict x, int n, S* __restrict out) {
  for (int i = 0; i < n; ++i) out[i] = -x[i];
}

// out (+)= F x for a column-major rows × cols matrix F of leading dimension ld
// (entries double or S): twelve, eight or four columns per sweep over unaliased
// arrays, so that the double instantiation vectorises.
template <class T, class S>
void gemv(const T* __restrict F, std::ptrdiff_t ld, int rows, int cols, const S* __restrict x, S* __restrict out,
          bool add) {
  int k = 0;
  if (!add) {  // the first columns assign (no separate zeroing)
    if (cols == 0) {
      for (int i = 0; i < rows; ++i) out[i] = S(0.0);
      return;
    }
    const T* __restrict c0 = F;
    const S x0 = x[0];
    if (cols >= 12 && rows >= gemv_twelve_min_rows) {  // twelve in one sweep
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const T* __restrict c4 = c3 + ld;
      const T* __restrict c5 = c4 + ld;
      const T* __restrict c6 = c5 + ld;
      const T* __restrict c7 = c6 + ld;
      const T* __restrict c8 = c7 + ld;
      const T* __restrict c9 = c8 + ld;
      const T* __restrict c10 = c9 + ld;
      const T* __restrict c11 = c10 + ld;
      const S x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5], x6 = x[6], x7 = x[7];
      const S x8 = x[8], x9 = x[9], x10 = x[10], x11 = x[11];
      for (int i = 0; i < rows; ++i)
        out[i] = (((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                  ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7))) +
                 ((c8[i] * x8 + c9[i] * x9) + (c10[i] * x10 + c11[i] * x11));
      k = 12;
    } else if (cols >= 8) {
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const T* __restrict c4 = c3 + ld;
      const T* __restrict c5 = c4 + ld;
      const T* __restrict c6 = c5 + ld;
      const T* __restrict c7 = c6 + ld;
      const S x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4], x5 = x[5], x6 = x[6], x7 = x[7];
      for (int i = 0; i < rows; ++i)
        out[i] = ((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                 ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7));
      k = 8;
    } else if (cols >= 4) {
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const S x1 = x[1], x2 = x[2], x3 = x[3];
      for (int i = 0; i < rows; ++i) out[i] = (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
      k = 4;
    } else {
      for (int i = 0; i < rows; ++i) out[i] = c0[i] * x0;
      k = 1;
    }
  }
  if (rows >= gemv_twelve_min_rows)
    for (; k + 12 <= cols; k += 12) {
      const T* __restrict c0 = F + k * ld;
      const T* __restrict c1 = c0 + ld;
      const T* __restrict c2 = c1 + ld;
      const T* __restrict c3 = c2 + ld;
      const T* __restrict c4 = c3 + ld;
      const T* __restrict c5 = c4 + ld;
      const T* __restrict c6 = c5 + ld;
      const T* __restrict c7 = c6 + ld;
      const T* __restrict c8 = c7 + ld;
      const T* __restrict c9 = c8 + ld;
      const T* __restrict c10 = c9 + ld;
      const T* __restrict c11 = c10 + ld;
      const S x0 = x[k], x1 = x[k + 1], x2 = x[k + 2], x3 = x[k + 3], x4 = x[k + 4], x5 = x[k + 5];
      const S x6 = x[k + 6], x7 = x[k + 7], x8 = x[k + 8], x9 = x[k + 9], x10 = x[k + 10], x11 = x[k + 11];
      for (int i = 0; i < rows; ++i)
        out[i] += (((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                   ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7))) +
                  ((c8[i] * x8 + c9[i] * x9) + (c10[i] * x10 + c11[i] * x11));
    }
  for (; k + 8 <= cols; k += 8) {
    const T* __restrict c0 = F + k * ld;
    const T* __restrict c1 = c0 + ld;
    const T* __restrict c2 = c1 + ld;
    const T* __restrict c3 = c2 + ld;
    const T* __restrict c4 = c3 + ld;
    const T* __restrict c5 = c4 + ld;
    const T* __restrict c6 = c5 + ld;
    const T* __restrict c7 = c6 + ld;
    const S x0 = x[k], x1 = x[k + 1], x2 = x[k + 2], x3 = x[k + 3];
    const S x4 = x[k + 4], x5 = x[k + 5], x6 = x[k + 6], x7 = x[k + 7];
    for (int i = 0; i < rows; ++i)
      out[i] += ((c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3)) +
                ((c4[i] * x4 + c5[i] * x5) + (c6[i] * x6 + c7[i] * x7));
  }
  for (; k + 4 <= cols; k += 4) {
    const T* __restrict c0 = F + k * ld;
    const T* __restrict c1 = c0 + ld;
    const T* __restrict c2 = c1 + ld;
    const T* __restrict c3 = c2 + ld;
    const S x0 = x[k], x1 = x[k + 1], x2 = x[k + 2], x3 = x[k + 3];
    for (int i = 0; i < rows; ++i) out[i] += (c0[i] * x0 + c1[i] * x1) + (c2[i] * x2 + c3[i] * x3);
  }
  for (; k < cols; ++k) {
    const T* __restrict c = F + k * ld;
    const S xk = x[k];
    for (int i = 0; i < rows; ++i) out[i] += c[i] * xk;
  }
}

// Two running sums, of the even and of the odd terms of a sum of products, added
// entry by entry and to each other at the end: the same operations for every S, and
// for double a vector of two (GCC and Clang), so that sums down a column vectorise
// without reassociation.
template <class S>
struct Lanes {
  S even, odd;
};
template <class S>
inline Lanes<S> lanes_zero() {
  return {S(0.0), S(0.0)};
}
// acc += (a_0 b_0, a_1 b_1).
template <class T, class S>
inline void lanes_add_products(Lanes<S>& acc, const T* a, const S* b) {
  acc.even += a[0] * b[0];
  acc.odd += a[1] * b[1];
}
template <class S>
inline S lanes_sum(const Lanes<S>& acc) {
  return acc.even + acc.odd;
}
#if defined(__GNUC__)
using Double2 = double __attribute__((vector_size(16)));
inline Double2 load_double2(const double* p) {
  Double2 v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
template <>
struct Lanes<double> {
  Double2 v;
};
template <>
inline Lanes<double> lanes_zero<double>() {
  return {Double2{0.0, 0.0}};
}
inline void lanes_add_products(Lanes<double>& acc, const double* a, const double* b) {
  acc.v += load_double2(a) * load_double2(b);
}
template <>
inline double lanes_sum<double>(const Lanes<double>& acc) {
  return acc.v[0] + acc.v[1];
}
#endif

// out_c (+)= Σ_i A_ic x_i (+ Σ_i B_ic y_i) for the columns of column-major rows × cols
// matrices A (entries S) and B (entries T, or none: B = nullptr), four columns at a
// time; each sum in two lanes over the pairs of rows (the last odd row added after).
template <class T, class S>
void column_sums(const S* __restrict A, const T* __restrict B, int rows, int cols, const S* __restrict x,
                 const S* __restrict y, S* __restrict out, bool add) {
  const int even_rows = rows - rows % 2;
  auto finish = [&](const Lanes<S>& acc, int c) {
    S v = lanes_sum(acc);
    if (even_rows < rows) {
      const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(c) * rows + even_rows;
      v += A[i] * x[even_rows];
      if (B) v += B[i] * y[even_rows];
    }
    out[c] = add ? out[c] + v : v;
  };
  int c = 0;
  for (; c + 4 <= cols; c += 4) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(c) * rows;
    Lanes<S> u0 = lanes_zero<S>(), u1 = lanes_zero<S>(), u2 = lanes_zero<S>(), u3 = lanes_zero<S>();
    if (B) {
      for (int i = 0; i < even_rows; i += 2) {
        lanes_add_products(u0, A + o + i, x + i);
        lanes_add_products(u0, B + o + i, y + i);
        lanes_add_products(u1, A + o + rows + i, x + i);
        lanes_add_products(u1, B + o + rows + i, y + i);
        lanes_add_products(u2, A + o + 2 * rows + i, x + i);
        lanes_add_products(u2, B + o + 2 * rows + i, y + i);
        lanes_add_products(u3, A + o + 3 * rows + i, x + i);
        lanes_add_products(u3, B + o + 3 * rows + i, y + i);
      }
    } else {
      for (int i = 0; i < even_rows; i += 2) {
        lanes_add_products(u0, A + o + i, x + i);
        lanes_add_products(u1, A + o + rows + i, x + i);
        lanes_add_products(u2, A + o + 2 * rows + i, x + i);
        lanes_add_products(u3, A + o + 3 * rows + i, x + i);
      }
    }
    finish(u0, c);
    finish(u1, c + 1);
    finish(u2, c + 2);
    finish(u3, c + 3);
  }
  for (; c < cols; ++c) {
    const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(c) * rows;
    Lanes<S> u = lanes_zero<S>();
    for (int i = 0; i < even_rows; i += 2) {
      lanes_add_products(u, A + o + i, x + i);
      if (B) lanes_add_products(u, B + o + i, y + i);
    }
    finish(u, c);
  }
}

// The block rows i..i+U−1, columns j..j+W−1 of gram = Σ_r A_r A_rᵀ for the
// shortening coordinates by mode, At (m rows of R: At[j·R + r] = a_r,j), each
// entry in two lanes over the pairs of r (the last odd r added after). gram: row major.
template <int U, int W, class S>
void gram_block(const S* __restrict At, int m, int R, int i, int j, S* __restrict gram) {
  Lanes<S> g[U][W];
  for (int u = 0; u < U; ++u)
    for (int w = 0; w < W; ++w) g[u][w] = lanes_zero<S>();
  const S* __restrict ai = At + static_cast<std::ptrdiff_t>(i) * R;
  const S* __restrict aj = At + static_cast<std::ptrdiff_t>(j) * R;
  const int even = R - R % 2;
  for (int r = 0; r < even; r += 2)
    for (int u = 0; u < U; ++u)
      for (int w = 0; w < W; ++w) lanes_add_products(g[u][w], ai + u * R + r, aj + w * R + r);
  for (int u = 0; u < U; ++u)
    for (int w = 0; w < W; ++w) {
      S v = lanes_sum(g[u][w]);
      if (even < R) v += ai[u * R + even] * aj[w * R + even];
      gram[(i + u) * m + j + w] = v;
    }
}
// gram = Σ_r a_r a_rᵀ (m × m, symmetric; row major, the upper triangle j >= i, which M
// reads, and the entries (i + 1, i) of even i) from At as in gram_block: the rows in
// pairs, from the diagonal on in blocks of two rows by up to six columns.
template <class S>
void gram_of(const S* __restrict At, int m, int R, S* __restrict gram) {
  int i = 0;
  for (; i + 2 <= m; i += 2) {
    int j = i;
    for (; j + 6 <= m; j += 6) gram_block<2, 6>(At, m, R, i, j, gram);
    if (j + 4 <= m) {
      gram_block<2, 4>(At, m, R, i, j, gram);
      j += 4;
    }
    if (j + 2 <= m) {
      gram_block<2, 2>(At, m, R, i, j, gram);
      j += 2;
    }
    if (j < m) gram_block<2, 1>(At, m, R, i, j, gram);
  }
  if (i < m) gram_block<1, 1>(At, m, R, i, i, gram);
}

}  // namespace flexarm::detail
