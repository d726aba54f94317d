"""Native loops of the controller for the builds compiled for one skeleton
(``SimSettings.kernel_code = 'native'``, see :mod:`mdcwarp.native`).

The generic Warp loops over the support index list load ``sup[k]`` and then the entries, one
iteration after the other; these do four iterations at once (independent partial sums for the
dot product; for the update, the loads of four entries before their stores), so four loads are
in flight. The dot product's rounding differs from the sequential loop (tests: 1e-9, float64).
"""

from __future__ import annotations

from .tree import array_ptr

__all__ = ["add2_sup", "cho_solve", "cholesky", "dot_sup", "gram_rhs", "mgs_rows", "proj_off", "sub_sup"]


def dot_sup(ctype: str) -> str:
    """a . b over the support entries k0..ns-1 (``sup`` holds DoF indices), four partial sums so
    four pairs of loads are in flight at once."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("a", const=True),
        array_ptr("b", const=True),
        array_ptr("sup", alias="s", const=True),
        "T_ s0 = T_(0), s1 = T_(0), s2 = T_(0), s3 = T_(0);",
        "int k = k0;",
        "for (; k + 4 <= ns; k += 4) {",
        "  const int i0 = *(const int*)(s_b + (long long)k * s_0), i1 = *(const int*)(s_b + (long long)(k + 1) * s_0);",
        "  const int i2 = *(const int*)(s_b + (long long)(k + 2) * s_0), i3 = *(const int*)(s_b + (long long)(k + 3) * s_0);",
        "  s0 += *(const T_*)(a_b + i0 * a_0) * *(const T_*)(b_b + i0 * b_0);",
        "  s1 += *(const T_*)(a_b + i1 * a_0) * *(const T_*)(b_b + i1 * b_0);",
        "  s2 += *(const T_*)(a_b + i2 * a_0) * *(const T_*)(b_b + i2 * b_0);",
        "  s3 += *(const T_*)(a_b + i3 * a_0) * *(const T_*)(b_b + i3 * b_0);",
        "}",
        "for (; k < ns; ++k) { const int i = *(const int*)(s_b + (long long)k * s_0);"
        " s0 += *(const T_*)(a_b + i * a_0) * *(const T_*)(b_b + i * b_0); }",
        "return (s0 + s1) + (s2 + s3);",
    ])


def sub_sup(ctype: str) -> str:
    """y -= cf x over the support entries k0..ns-1, four at a time (loads first, then stores)."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("y"),
        array_ptr("x", const=True),
        array_ptr("sup", alias="s", const=True),
        "int k = k0;",
        "for (; k + 4 <= ns; k += 4) {",
        "  const int i0 = *(const int*)(s_b + (long long)k * s_0), i1 = *(const int*)(s_b + (long long)(k + 1) * s_0);",
        "  const int i2 = *(const int*)(s_b + (long long)(k + 2) * s_0), i3 = *(const int*)(s_b + (long long)(k + 3) * s_0);",
        "  T_* p0 = (T_*)(y_b + i0 * y_0); T_* p1 = (T_*)(y_b + i1 * y_0);",
        "  T_* p2 = (T_*)(y_b + i2 * y_0); T_* p3 = (T_*)(y_b + i3 * y_0);",
        "  const T_ y0 = *p0 - cf * *(const T_*)(x_b + i0 * x_0), y1 = *p1 - cf * *(const T_*)(x_b + i1 * x_0);",
        "  const T_ y2 = *p2 - cf * *(const T_*)(x_b + i2 * x_0), y3 = *p3 - cf * *(const T_*)(x_b + i3 * x_0);",
        "  *p0 = y0; *p1 = y1; *p2 = y2; *p3 = y3;",
        "}",
        "for (; k < ns; ++k) { const int i = *(const int*)(s_b + (long long)k * s_0);"
        " T_* p = (T_*)(y_b + i * y_0); *p = *p - cf * *(const T_*)(x_b + i * x_0); }",
    ])


def add2_sup(ctype: str) -> str:
    """y1 += c1 x and y2 += c2 x over the support entries k0..ns-1, four at a time (x read once)."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("y1", alias="a"),
        array_ptr("y2", alias="b"),
        array_ptr("x", const=True),
        array_ptr("sup", alias="s", const=True),
        "int k = k0;",
        "for (; k + 4 <= ns; k += 4) {",
        "  int i[4]; T_ xv[4], av[4], bv[4];",
        "  for (int u = 0; u < 4; ++u) i[u] = *(const int*)(s_b + (long long)(k + u) * s_0);",
        "  for (int u = 0; u < 4; ++u) { xv[u] = *(const T_*)(x_b + i[u] * x_0);"
        " av[u] = *(const T_*)(a_b + i[u] * a_0); bv[u] = *(const T_*)(b_b + i[u] * b_0); }",
        "  for (int u = 0; u < 4; ++u) { *(T_*)(a_b + i[u] * a_0) = av[u] + c1 * xv[u];"
        " *(T_*)(b_b + i[u] * b_0) = bv[u] + c2 * xv[u]; }",
        "}",
        "for (; k < ns; ++k) { const int i = *(const int*)(s_b + (long long)k * s_0); const T_ xi = *(const T_*)(x_b + i * x_0);",
        "  T_* p = (T_*)(a_b + i * a_0); *p = *p + c1 * xi; T_* q = (T_*)(b_b + i * b_0); *q = *q + c2 * xi; }",
    ])


def mgs_rows(ctype: str) -> str:
    """The Gram-Schmidt step of ``mgs_rows`` (see the Warp version for the contract: row and
    vector ranges, ``book``, rows ``first``, ``first + stride``, ...) on two rows at a time: both
    dot products (four partial sums each, by support position mod 4) over the union of their
    overlaps with u, then both updates over u's range, so eight independent load chains are in
    flight instead of four. A row's result does not depend on which row it is paired with (terms
    outside its own overlap are exact zeros, and each term has a fixed partial sum), so lanes
    sharing the rows out by stride compute bit for bit what one thread computes."""
    def dot_block(rows):
        # partial sum q takes the support positions k = q mod 4: the loop starts at d0 rounded
        # down to a multiple of four (the positions below d0 add exact zeros: u or the row is zero
        # there), so a row's coefficient is the same whichever row it is paired with
        out = ["  int k = d0 & ~3;", "  for (; k + 4 <= d1; k += 4) {",
               "    int i_[4]; for (int q = 0; q < 4; ++q) i_[q] = *(const int*)(s_b + (long long)(k + q) * s_0);",
               "    T_ u_[4]; for (int q = 0; q < 4; ++q) u_[q] = *(const T_*)(u_b + i_[q] * u_0);"]
        for x in rows:
            out.append(f"    for (int q = 0; q < 4; ++q) s{x}[q] += *(const T_*)(y{x} + i_[q] * J_1) * u_[q];")
        out.append("  }")
        for q in range(3):
            out.append(f"  if (k + {q} < d1) {{ const int i = *(const int*)(s_b + (long long)(k + {q}) * s_0);"
                       " const T_ uu = *(const T_*)(u_b + i * u_0);")
            out += [f"    s{x}[{q}] += *(const T_*)(y{x} + i * J_1) * uu;" for x in rows]
            out.append("  }")
        return out

    def sub_one(x):
        return [f"  if (c{x} != T_(0)) {{ for (int k = ulo; k < uhi; ++k) {{ const int i = *(const int*)(s_b + (long long)k * s_0);",
                f"    T_* e = (T_*)(y{x} + i * J_1); *e = *e - c{x} * *(const T_*)(u_b + i * u_0); }} }}"]

    def sub_two():
        out = ["  int k = ulo;", "  for (; k + 4 <= uhi; k += 4) {",
               "    int i_[4]; for (int q = 0; q < 4; ++q) i_[q] = *(const int*)(s_b + (long long)(k + q) * s_0);",
               "    T_ u_[4]; for (int q = 0; q < 4; ++q) u_[q] = *(const T_*)(u_b + i_[q] * u_0);"]
        for x in "ab":
            out.append(f"    T_ v{x}[4]; for (int q = 0; q < 4; ++q) v{x}[q] = *(T_*)(y{x} + i_[q] * J_1) - c{x} * u_[q];")
        for x in "ab":
            out.append(f"    for (int q = 0; q < 4; ++q) *(T_*)(y{x} + i_[q] * J_1) = v{x}[q];")
        out += ["  }", "  for (; k < uhi; ++k) { const int i = *(const int*)(s_b + (long long)k * s_0);"
                " const T_ uu = *(const T_*)(u_b + i * u_0);"]
        out += [f"    {{ T_* e = (T_*)(y{x} + i * J_1); *e = *e - c{x} * uu; }}" for x in "ab"]
        out.append("  }")
        return out

    def finish(x):
        return [f"  const T_ c{x} = (s{x}[0] + s{x}[1]) + (s{x}[2] + s{x}[3]);",
                f"  if (book != 0) {{ *(T_*)(R_b + r{x} * R_0) = c{x};"
                f" T_* e = (T_*)(rn_b + r{x} * rn_0); *e = *e - c{x} * c{x}; }}",
                f"  if (c{x} != T_(0)) {{ int* l = (int*)(lo_b + r{x} * lo_0); int* h = (int*)(hi_b + r{x} * hi_0);"
                f" if (ulo < *l) *l = ulo; if (uhi > *h) *h = uhi; }}"]

    lines = [f"typedef {ctype} T_;",
             array_ptr("J", 2),
             array_ptr("rn"),
             array_ptr("Rk", alias="R"),
             array_ptr("lo"),
             array_ptr("hi"),
             array_ptr("u", const=True),
             array_ptr("sup", alias="s", const=True),
             "int a = first;",
             "while (true) {",
             "  int ra = -1, rb = -1, a0 = 0, a1 = 0, b0 = 0, b1 = 0;",
             "  while (a < r && rb < 0) {",
             "    if (a != p) {",
             "      bool ok = book == 0 || *(const T_*)(rn_b + a * rn_0) > T_(0);",
             "      const int l = *(const int*)(lo_b + a * lo_0), h = *(const int*)(hi_b + a * hi_0);",
             "      const int o0 = l > ulo ? l : ulo, o1 = h < uhi ? h : uhi;",
             "      ok = ok && o0 < o1;",
             "      if (ok) { if (ra < 0) { ra = a; a0 = o0; a1 = o1; } else { rb = a; b0 = o0; b1 = o1; } }",
             "      else if (book != 0) *(T_*)(R_b + a * R_0) = T_(0);",
             "    }",
             "    a += stride;",
             "  }",
             "  if (ra < 0) break;",
             "  char* ya = J_b + ra * J_0;",
             "  if (rb >= 0) {",
             "  char* yb = J_b + rb * J_0;",
             "  const int d0 = a0 < b0 ? a0 : b0, d1 = a1 > b1 ? a1 : b1;",
             "  T_ sa[4] = {T_(0), T_(0), T_(0), T_(0)}, sb[4] = {T_(0), T_(0), T_(0), T_(0)};"]
    lines += ["  {"] + dot_block("ab") + ["  }"] + finish("a") + finish("b")
    lines += ["  if (ca != T_(0) && cb != T_(0)) {"] + sub_two() + ["  } else {"] + sub_one("a") + sub_one("b") + ["  }"]
    lines += ["  } else {", "  const int d0 = a0, d1 = a1;", "  T_ sa[4] = {T_(0), T_(0), T_(0), T_(0)};"]
    lines += ["  {"] + dot_block("a") + ["  }"] + finish("a") + sub_one("a")
    lines += ["  }", "}"]
    return "\n".join(lines)


def proj_off(ctype: str) -> str:
    """``proj_off`` in blocks of four rows of V: the four coefficients against y as it stands
    before the block (classical Gram-Schmidt inside a block, modified between blocks; for
    orthonormal rows the two agree to rounding), then one pass y -= sum_q c_q V[a+q]. The four
    dot products share the loads of y, so their load chains overlap."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("y"),
        array_ptr("V", 2, const=True),
        array_ptr("sup", alias="s", const=True),
        "for (int a = a0; a < a1; a += 4) {",
        "  const int m = (a1 - a < 4) ? (a1 - a) : 4;",
        "  const char* v_[4]; for (int q = 0; q < 4; ++q) v_[q] = V_b + (long long)(a + (q < m ? q : 0)) * V_0;",
        "  T_ c_[4] = {T_(0), T_(0), T_(0), T_(0)};",
        "  for (int k = k0; k < ns; ++k) {",
        "    const long long i = *(const int*)(s_b + (long long)k * s_0);",
        "    const T_ yi = *(const T_*)(y_b + i * y_0);",
        "    for (int q = 0; q < 4; ++q) c_[q] += yi * *(const T_*)(v_[q] + i * V_1);",
        "  }",
        "  for (int q = m; q < 4; ++q) c_[q] = T_(0);",
        "  if (c_[0] == T_(0) && c_[1] == T_(0) && c_[2] == T_(0) && c_[3] == T_(0)) continue;",
        "  for (int k = k0; k < ns; ++k) {",
        "    const long long i = *(const int*)(s_b + (long long)k * s_0);",
        "    T_* e = (T_*)(y_b + i * y_0); T_ yi = *e;",
        "    for (int q = 0; q < 4; ++q) yi = yi - c_[q] * *(const T_*)(v_[q] + i * V_1);",
        "    *e = yi;",
        "  }",
        "}",
    ])


def _at(name: str, i: str, j: str) -> str:
    return f"(*(T_*)({name}_b + (long long)({i}) * {name}_0 + (long long)({j}) * {name}_1))"


def _at1(name: str, i: str) -> str:
    return f"(*(T_*)({name}_b + (long long)({i}) * {name}_0))"


def cholesky(ctype: str) -> str:
    """Lower Cholesky factor of M + lam2 I (k x k) into Lc: the Warp ``cholesky`` as plain C++
    (same operations, no per-access index checks; ``lanes`` > 1: the columns shared by the
    block's lanes, with its barrier)."""
    row = [f"    T_ s2 = {_at('M', 'i', 'j')};",
           f"    for (int p = 0; p < j; ++p) s2 -= {_at('Lc', 'i', 'p')} * {_at('Lc', 'j', 'p')};",
           f"    {_at('Lc', 'i', 'j')} = s2 / d;"]
    diag = [f"  T_ s = {_at('M', 'j', 'j')} + lam2;",
            f"  for (int p = 0; p < j; ++p) s -= {_at('Lc', 'j', 'p')} * {_at('Lc', 'j', 'p')};"]
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("M", 2), array_ptr("Lc", 2),
        "if (lanes == 1) {",
        "for (int j = 0; j < k; ++j) {"] + diag + [
        "  const T_ d = wp::sqrt(wp::max(s, T_(1e-30)));",
        f"  {_at('Lc', 'j', 'j')} = d;",
        "  for (int i = j + 1; i < k; ++i) {"] + row + [
        "  }",
        "}",
        "} else {",
        "for (int j = 0; j < k; ++j) {",
        "  if (lane == 0) {"] + diag + [
        f"  {_at('Lc', 'j', 'j')} = wp::sqrt(wp::max(s, T_(1e-30)));",
        "  }",
        "  WP_TILE_SYNC();",
        f"  const T_ d = {_at('Lc', 'j', 'j')};",
        "  for (int i = j + 1 + lane; i < k; i += lanes) {"] + row + [
        "  }",
        "  WP_TILE_SYNC();",
        "}",
        "}",
    ])


def cho_solve(ctype: str) -> str:
    """(Lc Lc^T) y = x in place (k entries): the Warp ``cho_solve`` as plain C++."""
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("Lc", 2), array_ptr("x"),
        "for (int i = 0; i < k; ++i) {",
        f"  T_ s = {_at1('x', 'i')};",
        f"  for (int p = 0; p < i; ++p) s -= {_at('Lc', 'i', 'p')} * {_at1('x', 'p')};",
        f"  {_at1('x', 'i')} = s / {_at('Lc', 'i', 'i')};",
        "}",
        "for (int i = k - 1; i >= 0; --i) {",
        f"  T_ s = {_at1('x', 'i')};",
        f"  for (int p = i + 1; p < k; ++p) s -= {_at('Lc', 'p', 'i')} * {_at1('x', 'p')};",
        f"  {_at1('x', 'i')} = s / {_at('Lc', 'i', 'i')};",
        "}",
    ])


def gram_rhs(ctype: str) -> str:
    """G = R R^T and ya = R ea, yp = R ep (R = Rc[:k, :r]), the entries first, first + stride, ...:
    the Warp ``gram_rhs`` as plain C++ (same operations per entry, no per-access index checks)."""
    entry = ["    T_ s = T_(0);",
             f"    for (int a = 0; a < r; ++a) s += {_at('Rc', 'i', 'a')} * {_at('Rc', 'j', 'a')};",
             f"    {_at('G', 'i', 'j')} = s; {_at('G', 'j', 'i')} = s;"]
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("Rc", 2), array_ptr("G", 2), array_ptr("ea"), array_ptr("ep"), array_ptr("ya"), array_ptr("yp"),
        "if (stride == 1) {",
        "  for (int i = 0; i < k; ++i) {",
        "  for (int j = i; j < k; ++j) {"] + entry + [
        "  }",
        "  }",
        "} else {",
        "  for (int idx = first; idx < k * k; idx += stride) {",
        "  const int i = idx / k, j = idx - (idx / k) * k;",
        "  if (j >= i) {"] + entry + [
        "  }",
        "  }",
        "}",
        "for (int i = first; i < k; i += stride) {",
        "  T_ sa = T_(0), sp = T_(0);",
        f"  for (int a = 0; a < r; ++a) {{ const T_ q = {_at('Rc', 'i', 'a')};"
        f" sa += q * {_at1('ea', 'a')}; sp += q * {_at1('ep', 'a')}; }}",
        f"  {_at1('ya', 'i')} = sa; {_at1('yp', 'i')} = sp;",
        "}",
    ])
