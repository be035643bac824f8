"""Prints the 256-layer ziggurat tables of accelsim's normal generator
(crates/accelsim/src/signal/normals.rs, constants X and F).

Marsaglia & Tsang, "The ziggurat method for generating random variables", J. Stat. Softw.
5(8), 2000: with f(x) = exp(-x^2/2), r = 3.6541528853610088 and v = 0.00492867323399 (the
area of each of the 256 layers: the base strip r*f(r) plus the tail beyond r, and each
rectangle above it),

    x[0] = v / f(r),  x[1] = r,  x[i+1] = sqrt(-2 ln(f(x[i]) + v / x[i])),  x[256] = 0,
    F[i] = f(x[i]).

Usage: python3 scripts/ziggurat_tables.py  (the module's test checks its constants against
the same recurrence).
"""
import math

N = 256
R = 3.6541528853610088
V = 0.00492867323399


def f(x):
    return math.exp(-0.5 * x * x)


x = [0.0] * (N + 1)
x[0] = V / f(R)
x[1] = R
for i in range(1, N - 1):
    x[i + 1] = math.sqrt(-2.0 * math.log(f(x[i]) + V / x[i]))
x[N] = 0.0


def rows(name, values):
    print(f"const {name}: [f64; 257] = [")
    for k in range(0, len(values), 4):
        print("    " + " ".join(f"{t!r}," for t in values[k:k + 4]))
    print("];")


rows("X", x)
rows("F", [f(t) for t in x])
