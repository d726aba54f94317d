"""Tree solves compiled for one skeleton: native code with the topology baked in.

The generic Warp functions in :mod:`mdcwarp.dynamics.kernels` walk the tree at run time
(``i = parent[i]``), so every step of a walk waits for the previous load: on a GPU, one thread
per trial, that chain of dependent loads is what the step spends its time on. Here the same
algorithms are written out for a fixed parent array as straight-line C++ (``wp.func_native``):
every index is a constant, the vectors live in registers, and the loads of one solve are
independent, so they overlap. Same arithmetic, same order of operations per entry as the
generic functions (results agree to rounding; tests compare them in float64).

Functions (``Lt`` the (n, n) factor of one trial, lower tree entries, any strides):

- ``ltdl_inplace(Lt) -> min pivot``: A = L^T D L in place (Featherstone's LTDL).
- ``ltdl_solve(Lt, x)``: x <- A^-1 x.
- ``whiten(Lt, x, out)``: out = D^1/2 L x.
- ``unwhiten(Lt, z, out)``: out = L^-1 D^-1/2 z.
- ``whitened_force(Lt, z, out)``: out += L^T D^1/2 z.
- ``marker_rows(...)``: a marker's Jacobian rows built, whitened and multiplied with z, zq in one pass.

The controller's support loops for the same builds are in :mod:`mdcwarp.native.loops`.
"""

from __future__ import annotations

import re

__all__ = ["ancestors", "array_ptr", "ctype", "marker_rows", "snippets"]


def ancestors(parent, k: int) -> list[int]:
    """Ancestors of DoF k, nearest first."""
    out, i = [], int(parent[k])
    while i >= 0:
        out.append(i)
        i = int(parent[i])
    return out


def array_ptr(name: str, dims: int = 1, alias: str | None = None, const: bool = False) -> str:
    """C++ line that opens the Warp array argument ``name`` for byte addressing: its data
    pointer ``{alias}_b`` and byte strides ``{alias}_0`` (and ``{alias}_1`` for dims 2)."""
    a = alias or name
    c = "const " if const else ""
    strides = ", ".join(f"{a}_{d} = {name}.strides[{d}]" for d in range(dims))
    return f"{c}char* {a}_b = ({c}char*){name}.data; const long long {strides};"


def _prelude(ctype: str, vecs=()) -> list[str]:
    return [f"typedef {ctype} T_;", array_ptr("Lt", 2)] + [array_ptr(v) for v in vecs]


def _L(i: int, j: int) -> str:
    return f"(*(T_*)(Lt_b + {i}LL * Lt_0 + {j}LL * Lt_1))"


def _V(v: str, i: int) -> str:
    return f"(*(T_*)({v}_b + {i}LL * {v}_0))"


def _load(v: str, n: int, reg: str) -> list[str]:
    return [f"T_ {reg}{i} = {_V(v, i)};" for i in range(n)]


def _stages(head: list[str], steps: list[list[str]], tail: list[str], min_loads: int = 24) -> str:
    """Run the steps (lists of lines) in stages of at least ``min_loads`` matrix loads, each stage
    one case of a loop over an opaque stage number (never unrolled, not threadable). Straight-line code would let the compiler hoist every load and
    address of a solve to the top and spill kilobytes of registers; this way only the vectors
    live across stages, and the loads inside one stage are independent and overlap."""
    stages, cur = [], []
    for lines in steps:
        cur += lines
        if sum(line.count("Lt_b +") for line in cur) >= min_loads:
            stages.append(cur)
            cur = []
    if cur:
        stages.append(cur)
    bases = sorted({b for line in head if line.startswith("char* ") for b in [line.split()[1]]})
    strides = sorted({m for line in head if line.startswith("char* ") for m in re.findall(r"\b(\w+_[01]) =", line)})
    # the base pointers and strides pass through an opaque move every iteration, so no address
    # or offset of a stage can be computed once outside the loop and held in registers through
    # all of them (hoisted stride products would fill the register file on their own)
    body = ["#pragma unroll 1", f"for (int stage_ = 0; stage_ < {len(stages)}; ++stage_) {{",
            "#if defined(__CUDA_ARCH__)",
            "int case_; asm volatile(\"mov.b32 %0, %1;\" : \"=r\"(case_) : \"r\"(stage_));"]
    body += [f"char* {b}s; asm volatile(\"mov.b64 %0, %1;\" : \"=l\"({b}s) : \"l\"({b}));" for b in bases]
    body += [f"long long {x}s; asm volatile(\"mov.b64 %0, %1;\" : \"=l\"({x}s) : \"l\"({x}));" for x in strides]
    body += ["#else", "int case_ = stage_;"] + [f"char* {b}s = {b};" for b in bases]
    body += [f"const long long {x}s = {x};" for x in strides] + ["#endif", "switch (case_) {"]
    pat = re.compile(r"\b(" + "|".join(strides) + r")\b") if strides else None
    for c, st in enumerate(stages):
        for b in bases:
            st = [line.replace(f"{b} +", f"{b}s +") for line in st]
        if pat is not None:
            st = [pat.sub(lambda m: m.group(1) + "s", line) for line in st]
        body += [f"case {c}: {{"] + ["  " + line for line in st] + ["} break;"]
    body += ["default: break;", "}", "}"]
    return "\n".join(head + body + tail)


def ltdl_solve(parent, ctype: str) -> str:
    n = len(parent)
    steps = [[f"v{i} = v{i} - {_L(k, i)} * v{k};" for i in ancestors(parent, k)] + [f"{_V('x', k)} = v{k};"]
             for k in range(n - 1, -1, -1)]
    steps += [[f"v{k} = v{k} / {_L(k, k)};", f"{_V('x', k)} = v{k};"] for k in range(n)]
    steps += [[f"v{k} = v{k} - {_L(k, i)} * v{i};" for i in ancestors(parent, k)] + [f"{_V('x', k)} = v{k};"]
              for k in range(n)]
    return _stages(_prelude(ctype, vecs=("x",)) + _load("x", n, "v"), steps, [])


def whiten(parent, ctype: str) -> str:
    n = len(parent)
    steps = [[f"o{k} = (v{k}" + "".join(f" + {_L(k, i)} * v{i}" for i in ancestors(parent, k))
              + f") * wp::sqrt({_L(k, k)});", f"{_V('out', k)} = o{k};"] for k in range(n)]
    return _stages(_prelude(ctype, vecs=("x", "out")) + _load("x", n, "v") + [f"T_ o{k};" for k in range(n)], steps, [])


def unwhiten(parent, ctype: str) -> str:
    n = len(parent)
    steps = [[f"o{k} = v{k} / wp::sqrt({_L(k, k)})"
              + "".join(f" - {_L(k, i)} * o{i}" for i in ancestors(parent, k)) + ";", f"{_V('out', k)} = o{k};"]
             for k in range(n)]
    return _stages(_prelude(ctype, vecs=("z", "out")) + _load("z", n, "v") + [f"T_ o{k};" for k in range(n)], steps, [])


def whitened_force(parent, ctype: str) -> str:
    n = len(parent)
    steps = [[f"{{ const T_ y = v{k} * wp::sqrt({_L(k, k)}); o{k} = o{k} + y;"]
             + [f"  o{i} = o{i} + {_L(k, i)} * y;" for i in ancestors(parent, k)] + ["}", f"{_V('out', k)} = o{k};"]
             for k in range(n - 1, -1, -1)]
    head = _prelude(ctype, vecs=("z", "out")) + _load("z", n, "v") + _load("out", n, "o")
    return _stages(head, steps, [])


def ltdl_inplace(parent, ctype: str, min_loads: int = 24) -> str:
    """Step k (leaves first): row k is loaded into registers (r_j, declared once for all steps),
    then each ancestor row i is loaded, updated and stored; the steps are cut into stages of at
    least ``min_loads`` accesses, so one stage's loads overlap without every address of a step
    being held at once (one stage per k, with strides the compiler can hoist, spills on a GPU)."""
    n = len(parent)
    steps = []
    for k in range(n - 1, -1, -1):
        anc = ancestors(parent, k)
        if not anc:
            continue
        steps.append([f"r{j} = {_L(k, j)};" for j in [k] + anc])
        for i in anc:
            st = [f"{{ const T_ a = r{i} / r{k};"]
            st += [f"  {_L(i, j)} = {_L(i, j)} - a * r{j};" for j in [i] + ancestors(parent, i)]
            st.append(f"  r{i} = a; {_L(k, i)} = a; }}")
            steps.append(st)
    tail = ["T_ dmin = " + _L(0, 0) + ";"] + [f"dmin = wp::min(dmin, {_L(k, k)});" for k in range(1, n)]
    head = _prelude(ctype) + [f"T_ r{j} = T_(0);" for j in range(n)]
    return _stages(head, steps, tail + ["return dmin;"], min_loads=min_loads)


def marker_rows(parent, ctype: str, marker_links) -> str:
    """A marker's three task rows in one pass, for a marker on a link in ``marker_links``: Jacobian
    columns sv_j + sw_j x x along the path, whitened in registers (the operations of the generic
    ``whiten_rows3``), stored once into rows row..row+2 of J, their products with z and zq summed
    along the path (leaf first) into dz/dzq[row..row+2] and their squared norms into
    nrm[row..row+2]. Returns 0 for a link without a case (the caller falls back to the generic
    functions), 1 otherwise. Only the path entries
    are written: the rest of the three rows must be zero already (the controller leaves its rows
    zero after each level)."""
    def jx(c, j):
        return f"(*(T_*)(J_b + (long long)(row + {c}) * J_0 + {j}LL * J_1))"

    s = [f"typedef {ctype} T_;", "typedef wp::vec_t<3, T_> V3_;", array_ptr("Lt", 2), array_ptr("J", 2)]
    s += [array_ptr(v) for v in ("sw", "sv", "z", "zq", "dz", "dzq", "nrm")]
    s.append("switch (leaf) {")
    for leaf in sorted({int(x) for x in marker_links if int(x) >= 0}):
        path = [leaf] + ancestors(parent, leaf)
        s.append(f"case {leaf}: {{")
        for j in path:
            s.append(f"  const V3_ col{j} = *(const V3_*)(sv_b + {j}LL * sv_0) + wp::cross(*(const V3_*)(sw_b + {j}LL * sw_0), x);")
            s += [f"  T_ x{c}_{j} = col{j}.c[{c}];" for c in range(3)]
        for k in path:
            for i in ancestors(parent, k):
                s.append(f"  {{ const T_ l = {_L(k, i)};" + "".join(f" x{c}_{i} = x{c}_{i} - l * x{c}_{k};" for c in range(3)) + " }")
            s.append(f"  {{ const T_ sc = T_(1) / wp::sqrt({_L(k, k)});" + "".join(f" x{c}_{k} = x{c}_{k} * sc;" for c in range(3)) + " }")
        s += [f"  {jx(c, j)} = x{c}_{j};" for j in path for c in range(3)]
        for out, v in (("dz", "z"), ("dzq", "zq")):
            for c in range(3):
                terms = " + ".join(f"x{c}_{j} * {_V(v, j)}" for j in path)
                s.append(f"  (*(T_*)({out}_b + (long long)(row + {c}) * {out}_0)) = T_(0) + {terms};")
        for c in range(3):
            terms = " + ".join(f"x{c}_{j} * x{c}_{j}" for j in path)
            s.append(f"  (*(T_*)(nrm_b + (long long)(row + {c}) * nrm_0)) = T_(0) + {terms};")
        s.append("} return 1;")
    s += ["default: return 0;", "}"]
    return "\n".join(s)


def ctype(scalar) -> str:
    """C++ name of a Warp scalar type in the snippets."""
    import warp as wp

    return "wp::float64" if scalar == wp.float64 else "wp::float32"


def snippets(parent, ctype: str, marker_links=()) -> dict[str, str]:
    """C++ bodies of the tree functions for ``parent`` (tuple of ints), scalar ``ctype``; the
    marker-row whitening has one straight-line case per link in ``marker_links``."""
    out = {f.__name__: f(parent, ctype) for f in (ltdl_inplace, ltdl_solve, whiten, unwhiten, whitened_force)}
    out["marker_rows"] = marker_rows(parent, ctype, marker_links)
    return out
