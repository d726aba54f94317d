"""Native loops of the controller for the builds compiled for one skeleton
(``SimSettings.kernel_code = 'native'``, see :mod:`mdcwarp.dynamics.treecode`).

On a GPU one thread runs one trial and each global load waits several hundred cycles, so what
costs is the number of *dependent* load rounds, not the arithmetic. The generic Warp loops over
the support index list load ``sup[k]``, then the entries it points to, one position after the
other; these loops take positions four at a time (``_chunks``): the indices of the next four are
loaded before the entries of the current four are used or stored, partial sums are independent,
and the last, partial chunk is masked instead of finishing one position at a time. Row loops
take four rows at a time (their range flags in one round, their products sharing the loads of
the vector). Dot products round differently from the sequential loops (tests: 1e-9, float64);
the updates and copies do the same operations as the Warp versions.
"""

from __future__ import annotations

from ..dynamics.treecode import array_ptr

__all__ = ["add2_sup", "argmax_above", "cho_solve", "cholesky", "clear_rows", "dot_sup", "gram_rhs", "mgs_rows",
           "proj_off", "row_norms", "set_basis", "sub_sup"]

W = 4
"""Positions (and rows) per chunk."""


def _idx(pos: str) -> str:
    return f"(*(const int*)(s_b + (long long)({pos}) * s_0))"


def _chunks(k0: str, k1: str, body: list[str], tag: str = "") -> list[str]:
    """Loop over support positions k0..k1-1 in chunks of W: inside ``body``, ``i{tag}[q]`` is the
    DoF index of position k + q and ``m{tag}[q]`` whether that position is in range (out of range
    the index repeats the last valid one, so every address stays inside the arrays). The next
    chunk's indices are loaded before the body runs (before its stores)."""
    i, m, n = f"i{tag}", f"m{tag}", f"nx{tag}_"
    return [
        f"if ({k0} < {k1}) {{",
        f"  int {n}[{W}];",
        f"  for (int q = 0; q < {W}; ++q) {n}[q] = {_idx(f'{k0} + q < {k1} ? {k0} + q : {k1} - 1')};",
        f"  for (int k = {k0}; k < {k1}; k += {W}) {{",
        f"    int {i}[{W}]; bool {m}[{W}];",
        f"    for (int q = 0; q < {W}; ++q) {{ {i}[q] = {n}[q]; {m}[q] = k + q < {k1}; }}",
        f"    if (k + {W} < {k1}) for (int q = 0; q < {W}; ++q)"
        f" {n}[q] = {_idx(f'k + {W} + q < {k1} ? k + {W} + q : {k1} - 1')};",
        *["    " + b for b in body],
        "  }",
        "}",
    ]


def _el(v: str, i: str, stride: str | None = None) -> str:
    return f"(*(T_*)({v}_b + (long long)({i}) * {stride or v + '_0'}))"


def _cel(v: str, i: str, stride: str | None = None) -> str:
    return f"(*(const T_*)({v}_b + (long long)({i}) * {stride or v + '_0'}))"


def dot_sup(ctype: str) -> str:
    """a . b over the support entries k0..ns-1 (``sup`` holds DoF indices)."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("a", const=True), array_ptr("b", const=True), array_ptr("sup", alias="s", const=True),
        f"T_ s_[{W}]; for (int q = 0; q < {W}; ++q) s_[q] = T_(0);",
        *_chunks("k0", "ns", [f"for (int q = 0; q < {W}; ++q) if (m[q]) s_[q] += {_cel('a', 'i[q]')} * {_cel('b', 'i[q]')};"]),
        "return (s_[0] + s_[1]) + (s_[2] + s_[3]);",
    ])


def sub_sup(ctype: str) -> str:
    """y -= cf x over the support entries k0..ns-1."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("y"), array_ptr("x", const=True), array_ptr("sup", alias="s", const=True),
        *_chunks("k0", "ns", [
            f"T_ v_[{W}]; for (int q = 0; q < {W}; ++q) if (m[q]) v_[q] = {_el('y', 'i[q]')} - cf * {_cel('x', 'i[q]')};",
            f"for (int q = 0; q < {W}; ++q) if (m[q]) {_el('y', 'i[q]')} = v_[q];"]),
    ])


def add2_sup(ctype: str) -> str:
    """y1 += c1 x and y2 += c2 x over the support entries k0..ns-1 (x read once)."""
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("y1", alias="a"), array_ptr("y2", alias="b"), array_ptr("x", const=True),
        array_ptr("sup", alias="s", const=True),
        *_chunks("k0", "ns", [
            f"T_ va[{W}], vb[{W}];",
            f"for (int q = 0; q < {W}; ++q) if (m[q]) {{ const T_ xq = {_cel('x', 'i[q]')};"
            f" va[q] = {_el('a', 'i[q]')} + c1 * xq; vb[q] = {_el('b', 'i[q]')} + c2 * xq; }}",
            f"for (int q = 0; q < {W}; ++q) if (m[q]) {{ {_el('a', 'i[q]')} = va[q]; {_el('b', 'i[q]')} = vb[q]; }}"]),
    ])


def mgs_rows(ctype: str) -> str:
    """The Gram-Schmidt step of ``mgs_rows`` (see the Warp version for the contract: row and
    vector ranges, ``book``) on four rows at a time: their flags (rn, ranges) in one round, the
    four dot products over the union of their overlaps with u (terms outside a row's own overlap
    are exact zeros), then the updates of the rows with a non-zero coefficient over u's range."""
    J1 = "J_1"
    dot = [f"T_ u_[{W}]; for (int q = 0; q < {W}; ++q) u_[q] = m[q] ? {_cel('u', 'i[q]')} : T_(0);",
           f"for (int x = 0; x < {W}; ++x) if (ok_[x]) for (int q = 0; q < {W}; ++q)"
           f" acc[x] += *(const T_*)(y_[x] + (long long)i[q] * {J1}) * u_[q];"]
    sub = [f"T_ u_[{W}]; for (int q = 0; q < {W}; ++q) if (m[q]) u_[q] = {_cel('u', 'i[q]')};",
           f"T_ v_[{W}][{W}];",
           f"for (int x = 0; x < {W}; ++x) if (c_[x] != T_(0)) for (int q = 0; q < {W}; ++q)"
           f" if (m[q]) v_[x][q] = *(T_*)(y_[x] + (long long)i[q] * {J1}) - c_[x] * u_[q];",
           f"for (int x = 0; x < {W}; ++x) if (c_[x] != T_(0)) for (int q = 0; q < {W}; ++q)"
           f" if (m[q]) *(T_*)(y_[x] + (long long)i[q] * {J1}) = v_[x][q];"]
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("J", 2), array_ptr("rn"), array_ptr("Rk", alias="R"), array_ptr("lo"), array_ptr("hi"),
        array_ptr("u", const=True), array_ptr("sup", alias="s", const=True),
        f"for (int a = 0; a < r; a += {W}) {{",
        f"  char* y_[{W}]; bool ok_[{W}]; int l_[{W}], h_[{W}];",
        "  int d0 = 0x7fffffff, d1 = -1;",
        f"  for (int x = 0; x < {W}; ++x) {{",
        "    const int row = a + x; const bool v = row < r && row != p; const int rs = v ? row : a;",
        "    l_[x] = *(const int*)(lo_b + rs * lo_0); h_[x] = *(const int*)(hi_b + rs * hi_0);",
        "    const T_ rv = book != 0 ? *(const T_*)(rn_b + rs * rn_0) : T_(1);",
        "    const int o0 = l_[x] > ulo ? l_[x] : ulo, o1 = h_[x] < uhi ? h_[x] : uhi;",
        "    ok_[x] = v && rv > T_(0) && o0 < o1;",
        "    if (v && !ok_[x] && book != 0) *(T_*)(R_b + row * R_0) = T_(0);",
        "    if (ok_[x]) { d0 = o0 < d0 ? o0 : d0; d1 = o1 > d1 ? o1 : d1; }",
        "    y_[x] = J_b + (long long)rs * J_0;",
        "  }",
        "  if (d1 < 0) continue;",
        f"  T_ acc[{W}]; for (int x = 0; x < {W}; ++x) acc[x] = T_(0);",
        *["  " + s for s in _chunks("d0", "d1", dot)],
        f"  T_ c_[{W}]; bool any = false;",
        f"  for (int x = 0; x < {W}; ++x) {{",
        "    c_[x] = ok_[x] ? acc[x] : T_(0);",
        "    if (ok_[x]) {",
        "      const int row = a + x;",
        "      if (book != 0) { *(T_*)(R_b + row * R_0) = c_[x]; T_* e = (T_*)(rn_b + row * rn_0); *e = *e - c_[x] * c_[x]; }",
        "      if (c_[x] != T_(0)) { any = true;",
        "        if (ulo < l_[x]) *(int*)(lo_b + row * lo_0) = ulo; if (uhi > h_[x]) *(int*)(hi_b + row * hi_0) = uhi; }",
        "    }",
        "  }",
        "  if (!any) continue;",
        *["  " + s for s in _chunks("ulo", "uhi", sub)],
        "}",
    ])


def proj_off(ctype: str) -> str:
    """``proj_off`` in blocks of four rows of V: the four coefficients against y as it stands
    before the block (classical Gram-Schmidt inside a block, modified between blocks; for
    orthonormal rows the two agree to rounding), then one pass y -= sum_q c_q V[a+q]. The four
    dot products share the loads of y."""
    dot = [f"T_ y_[{W}]; for (int q = 0; q < {W}; ++q) y_[q] = m[q] ? {_cel('y', 'i[q]')} : T_(0);",
           f"for (int x = 0; x < {W}; ++x) for (int q = 0; q < {W}; ++q)"
           " acc[x] += y_[q] * *(const T_*)(v_[x] + (long long)i[q] * V_1);"]
    sub = [f"T_ y_[{W}];",
           f"for (int q = 0; q < {W}; ++q) if (m[q]) {{ T_ yi = {_el('y', 'i[q]')};"
           f" for (int x = 0; x < {W}; ++x) yi = yi - c_[x] * *(const T_*)(v_[x] + (long long)i[q] * V_1); y_[q] = yi; }}",
           f"for (int q = 0; q < {W}; ++q) if (m[q]) {_el('y', 'i[q]')} = y_[q];"]
    return "\n".join([
        f"typedef {ctype} T_;",
        array_ptr("y"), array_ptr("V", 2, const=True), array_ptr("sup", alias="s", const=True),
        f"for (int a = a0; a < a1; a += {W}) {{",
        f"  const int mv = (a1 - a < {W}) ? (a1 - a) : {W};",
        f"  const char* v_[{W}]; for (int x = 0; x < {W}; ++x) v_[x] = V_b + (long long)(a + (x < mv ? x : 0)) * V_0;",
        f"  T_ acc[{W}]; for (int x = 0; x < {W}; ++x) acc[x] = T_(0);",
        *["  " + s for s in _chunks("k0", "ns", dot)],
        f"  T_ c_[{W}]; for (int x = 0; x < {W}; ++x) c_[x] = x < mv ? acc[x] : T_(0);",
        "  if (c_[0] == T_(0) && c_[1] == T_(0) && c_[2] == T_(0) && c_[3] == T_(0)) continue;",
        *["  " + s for s in _chunks("k0", "ns", sub)],
        "}",
    ])


def _rows4(head: list[str], body: list[str], tail: list[str], cap: str = "") -> list[str]:
    """Rows 0..r-1 of J (ranges lo/hi, capped above at ``cap`` when given) four at a time, over
    the union of their ranges: ``y_[x]`` row pointers, ``l_[x]``/``h_[x]`` ranges, ``v_[x]``
    whether row a + x exists and its range is not empty (``head`` before the positions, ``tail``
    after them)."""
    capped = f" if (h > {cap}) h = {cap};" if cap else ""
    return [
        f"for (int a = 0; a < r; a += {W}) {{",
        f"  char* y_[{W}]; bool v_[{W}]; int l_[{W}], h_[{W}];",
        "  int d0 = 0x7fffffff, d1 = -1;",
        f"  for (int x = 0; x < {W}; ++x) {{",
        "    const int row = a + x; const int rs = row < r ? row : a;",
        f"    const int l = *(const int*)(lo_b + rs * lo_0); int h = *(const int*)(hi_b + rs * hi_0);{capped}",
        "    l_[x] = l; h_[x] = h; v_[x] = row < r && l < h; y_[x] = J_b + (long long)rs * J_0;",
        "    if (v_[x]) { d0 = l < d0 ? l : d0; d1 = h > d1 ? h : d1; }",
        "  }",
        *["  " + s for s in head],
        *["  " + s for s in _chunks("d0", "d1", body)],
        *["  " + s for s in tail],
        "}",
    ]


def clear_rows(ctype: str) -> str:
    """Zero rows 0..r-1 of J at their support positions lo[a]..min(hi[a], cap)-1, then, if
    ``setlo``, raise lo[a] to cap (rows are zero outside their ranges)."""
    body = [f"for (int x = 0; x < {W}; ++x) if (v_[x]) for (int q = 0; q < {W}; ++q)"
            " if (m[q] && k + q >= l_[x] && k + q < h_[x]) *(T_*)(y_[x] + (long long)i[q] * J_1) = T_(0);"]
    lines = [f"typedef {ctype} T_;", array_ptr("J", 2), array_ptr("lo"), array_ptr("hi"),
             array_ptr("sup", alias="s", const=True)]
    lines += _rows4([], body, [], cap="cap")
    lines += ["if (setlo != 0) for (int a = 0; a < r; ++a) { int* l = (int*)(lo_b + a * lo_0); if (*l < cap) *l = cap; }"]
    return "\n".join(lines)


def row_norms(ctype: str) -> str:
    """rn[a] = squared norm of row a of J over its support range (0 for an empty range), four
    rows at a time over the union of their ranges (a row is zero outside its own)."""
    body = [f"for (int x = 0; x < {W}; ++x) if (v_[x]) for (int q = 0; q < {W}; ++q)"
            f" if (m[q]) {{ const T_ e = *(const T_*)(y_[x] + (long long)i[q] * J_1); acc[x] += e * e; }}"]
    head = [f"T_ acc[{W}]; for (int x = 0; x < {W}; ++x) acc[x] = T_(0);"]
    lines = [f"typedef {ctype} T_;", array_ptr("J", 2), array_ptr("lo"), array_ptr("hi"), array_ptr("rn"),
             array_ptr("sup", alias="s", const=True)]
    tail = [f"for (int x = 0; x < {W}; ++x) if (a + x < r) *(T_*)(rn_b + (a + x) * rn_0) ="
            " v_[x] ? acc[x] : T_(0);"]
    return "\n".join(lines + _rows4(head, body, tail))


def argmax_above(ctype: str) -> str:
    """First a in 0..r-1 with the largest rn[a] > cut, or -1 (rn loaded four at a time)."""
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("rn"),
        "int p = -1; T_ best = cut;",
        f"for (int a = 0; a < r; a += {W}) {{",
        f"  T_ v_[{W}]; for (int x = 0; x < {W}; ++x) v_[x] = {_el('rn', 'a + x < r ? a + x : a')};",
        f"  for (int x = 0; x < {W}; ++x) if (a + x < r && v_[x] > best) {{ best = v_[x]; p = a + x; }}",
        "}",
        "return p;",
    ])


def set_basis(ctype: str) -> str:
    """u = 0 on all n entries, then u[sup[k]] = y[sup[k]] / sq for support positions k0..k1-1."""
    body = [f"T_ v_[{W}]; for (int q = 0; q < {W}; ++q) if (m[q]) v_[q] = {_cel('y', 'i[q]')} / sq;",
            f"for (int q = 0; q < {W}; ++q) if (m[q]) {_el('u', 'i[q]')} = v_[q];"]
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("u"), array_ptr("y", const=True), array_ptr("sup", alias="s", const=True),
        f"for (int i = 0; i < n; ++i) {_el('u', 'i')} = T_(0);",
        *_chunks("k0", "k1", body),
    ])


def _at(name: str, i: str, j: str) -> str:
    return f"(*(T_*)({name}_b + (long long)({i}) * {name}_0 + (long long)({j}) * {name}_1))"


def _at1(name: str, i: str) -> str:
    return f"(*(T_*)({name}_b + (long long)({i}) * {name}_0))"


def cholesky(ctype: str) -> str:
    """Lower Cholesky factor of M + lam2 I (k x k) into Lc: column by column, the entries below
    the diagonal four rows at a time, the inner products over four columns at a time."""
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("M", 2), array_ptr("Lc", 2),
        "for (int j = 0; j < k; ++j) {",
        f"  T_ s4[{W}] = {{T_(0), T_(0), T_(0), T_(0)}};",
        f"  for (int p = 0; p < j; p += {W}) for (int q = 0; q < {W}; ++q)"
        f" if (p + q < j) {{ const T_ e = {_at('Lc', 'j', 'p + q')}; s4[q] += e * e; }}",
        f"  const T_ s = {_at('M', 'j', 'j')} + lam2 - ((s4[0] + s4[1]) + (s4[2] + s4[3]));",
        "  const T_ d = wp::sqrt(wp::max(s, T_(1e-30)));",
        f"  {_at('Lc', 'j', 'j')} = d;",
        f"  for (int i = j + 1; i < k; i += {W}) {{",
        f"    int ri[{W}]; for (int x = 0; x < {W}; ++x) ri[x] = i + x < k ? i + x : i;",
        f"    T_ a4[{W}]; for (int x = 0; x < {W}; ++x) a4[x] = T_(0);",
        f"    for (int p = 0; p < j; p += {W}) {{",
        f"      T_ lj[{W}]; for (int q = 0; q < {W}; ++q) lj[q] = p + q < j ? {_at('Lc', 'j', 'p + q')} : T_(0);",
        f"      for (int x = 0; x < {W}; ++x) for (int q = 0; q < {W}; ++q)"
        f" if (p + q < j) a4[x] += {_at('Lc', 'ri[x]', 'p + q')} * lj[q];",
        "    }",
        f"    for (int x = 0; x < {W}; ++x) if (i + x < k)"
        f" {_at('Lc', 'i + x', 'j')} = ({_at('M', 'i + x', 'j')} - (a4[x])) / d;",
        "  }",
        "}",
    ])


def cho_solve(ctype: str) -> str:
    """(Lc Lc^T) y = x in place (k entries): forward and back substitution, each inner product
    over four entries at a time."""
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("Lc", 2), array_ptr("x"),
        "for (int i = 0; i < k; ++i) {",
        f"  T_ s4[{W}] = {{T_(0), T_(0), T_(0), T_(0)}};",
        f"  for (int p = 0; p < i; p += {W}) for (int q = 0; q < {W}; ++q)"
        f" if (p + q < i) s4[q] += {_at('Lc', 'i', 'p + q')} * {_at1('x', 'p + q')};",
        f"  {_at1('x', 'i')} = ({_at1('x', 'i')} - ((s4[0] + s4[1]) + (s4[2] + s4[3]))) / {_at('Lc', 'i', 'i')};",
        "}",
        "for (int i = k - 1; i >= 0; --i) {",
        f"  T_ s4[{W}] = {{T_(0), T_(0), T_(0), T_(0)}};",
        f"  for (int p = i + 1; p < k; p += {W}) for (int q = 0; q < {W}; ++q)"
        f" if (p + q < k) s4[q] += {_at('Lc', 'p + q', 'i')} * {_at1('x', 'p + q')};",
        f"  {_at1('x', 'i')} = ({_at1('x', 'i')} - ((s4[0] + s4[1]) + (s4[2] + s4[3]))) / {_at('Lc', 'i', 'i')};",
        "}",
    ])


def gram_rhs(ctype: str) -> str:
    """G = R R^T and ya = R ea, yp = R ep (R = Rc[:k, :r]): the entries of G four columns at a
    time, every sum over four entries of a row at a time."""
    return "\n".join([
        f"typedef {ctype} T_;", array_ptr("Rc", 2), array_ptr("G", 2), array_ptr("ea"), array_ptr("ep"),
        array_ptr("ya"), array_ptr("yp"),
        "for (int i = 0; i < k; ++i) {",
        f"  for (int j = i; j < k; j += {W}) {{",
        f"    int rj[{W}]; for (int x = 0; x < {W}; ++x) rj[x] = j + x < k ? j + x : j;",
        f"    T_ g4[{W}]; for (int x = 0; x < {W}; ++x) g4[x] = T_(0);",
        f"    for (int a = 0; a < r; a += {W}) {{",
        f"      T_ ri[{W}]; for (int q = 0; q < {W}; ++q) ri[q] = a + q < r ? {_at('Rc', 'i', 'a + q')} : T_(0);",
        f"      for (int x = 0; x < {W}; ++x) for (int q = 0; q < {W}; ++q)"
        f" if (a + q < r) g4[x] += ri[q] * {_at('Rc', 'rj[x]', 'a + q')};",
        "    }",
        f"    for (int x = 0; x < {W}; ++x) if (j + x < k) {{ const T_ s = g4[x];"
        f" {_at('G', 'i', 'j + x')} = s; {_at('G', 'j + x', 'i')} = s; }}",
        "  }",
        "}",
        f"for (int i = 0; i < k; i += {W}) {{",
        f"  int ri[{W}]; for (int x = 0; x < {W}; ++x) ri[x] = i + x < k ? i + x : i;",
        f"  T_ sa[{W}], sp[{W}]; for (int x = 0; x < {W}; ++x) {{ sa[x] = T_(0); sp[x] = T_(0); }}",
        f"  for (int a = 0; a < r; a += {W}) {{",
        f"    T_ e1[{W}], e2[{W}];",
        f"    for (int q = 0; q < {W}; ++q) {{ e1[q] = a + q < r ? {_at1('ea', 'a + q')} : T_(0);"
        f" e2[q] = a + q < r ? {_at1('ep', 'a + q')} : T_(0); }}",
        f"    for (int x = 0; x < {W}; ++x) for (int q = 0; q < {W}; ++q) if (a + q < r) {{"
        f" const T_ c = {_at('Rc', 'ri[x]', 'a + q')}; sa[x] += c * e1[q]; sp[x] += c * e2[q]; }}",
        "  }",
        f"  for (int x = 0; x < {W}; ++x) if (i + x < k) {{ {_at1('ya', 'i + x')} = sa[x]; {_at1('yp', 'i + x')} = sp[x]; }}",
        "}",
    ])
