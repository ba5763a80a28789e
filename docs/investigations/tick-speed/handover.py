"""What numba's hand-over of arguments costs: a trivial kernel called with floats, arrays, tuples, a record."""
import timeit

import numba as nb
import numpy as np


@nb.njit
def f1(a):
    return 0
@nb.njit
def f4(a, b, c, d):
    return 0
@nb.njit
def fstar(*a):
    return 0


def T(f, *x):
    f(*x)  # compile
    return min(timeit.repeat(lambda: f(*x), number=50000, repeat=7)) / 50000 * 1e6


arrs = [np.zeros(3) for _ in range(23)]
print("f1(float)", T(f1, 0.5))
print("f4(4 arrays)", T(f4, *arrs[:4]))
print("f1(tuple of 4 arrays)", T(f1, tuple(arrs[:4])))
print("f1(tuple of 23 arrays)", T(f1, tuple(arrs)))
print("fstar(23 arrays)", T(fstar, *arrs))
mixed = (0.1, np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(3), 0.2, np.zeros(8), np.zeros((300, 300)),
         np.zeros(5), np.zeros(2), np.zeros((8, 3)), 0.05, 0.1)
print("f1(mixed params tuple 13)", T(f1, mixed))
dt = np.dtype([(f"f{i}", np.float64, (3,)) for i in range(23)])
print("f1(record array (1,) 23 fields)", T(f1, np.zeros(1, dt)))
