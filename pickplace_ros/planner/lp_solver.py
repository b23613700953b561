# Copyright 2026 The pickplace_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
One sparse LP solved by HiGHS, warm-started from a previous basis (the optimal mode's solver).

The optimal mode solves tens of LPs per window that differ a little (the
durations move the dynamics coefficients, the working set gains rows): from
scratch each takes hundreds of dual simplex iterations, from the previous
optimal basis a few tens.  scipy's ``milp`` cannot take a basis, so the
solver talks to the HiGHS binding that scipy ships (``scipy.optimize.
_highspy._core``, no new dependency); where that private module is missing
it falls back to ``milp`` (cold starts only, the same answers to the LP's
tolerance).

A :class:`Basis` names its rows (ids of the caller's global row list), so a
basis found on one working set starts an LP on a larger one: rows in both
keep their status, a new row starts basic (its slack).  From a given basis
the dual simplex prices by Devex (steepest edge would first compute its
weights, a solve per row: most of a warm LP's time).  Where the caller
knows a primal feasible start for the columns and rows it appended (the
smooth solve's |u| bounds, :meth:`.phase_lp.ChainLP.solve_fixed`), the
primal simplex runs from it (measured on bench/optimal_speed.py's 100
waypoints: 2,058 iterations for the 40 smooth solves instead of 7,704),
the dual one from the plain basis if it does not finish.  The iteration
caps are counts, never times, so a result does not depend on the
machine's load.
"""

import threading
import warnings

import numpy as np
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, milp

try:        # scipy >= 1.15 ships the HiGHS binding it uses itself.
    from scipy.optimize._highspy import _core
except ImportError:     # pragma: no cover - an older scipy: milp, cold
    _core = None

#: Tight feasibility: the rows' residuals become the trajectory's drift from its LP states.
#: (1e-9; at 1e-10 the dual simplex can crawl for a minute on an infeasible LP.)
PRIMAL_TOLERANCE = 1e-9
DUAL_TOLERANCE = 1e-7
#: Whether the direct binding is used (tests switch it off to compare with milp).
DIRECT = _core is not None
# HiGHS's MatrixFormat::kRowwise and ObjSense::kMinimize.
_ROWWISE, _MINIMIZE = 2, 1
# HiGHS's simplex_strategy values: the dual (serial, its default) and the primal simplex.
_DUAL, _PRIMAL = 1, 4
# HiGHS's simplex_dual_edge_weight_strategy values.
_DEVEX, _STEEPEST_EDGE = 1, 2
#: Primal simplex iterations allowed per appended column from a caller's start (see solve).
PRIMAL_PER_COLUMN = 5
# HighsBasisStatus by its code, and the codes used.
_STATUS = (np.array([_core.HighsBasisStatus(i) for i in range(5)], dtype=object)
           if _core is not None else None)
_LOWER, _BASIC, _UPPER, _ZERO = 0, 1, 2, 3
# Per thread, its HiGHS object (_highs_object).
_LOCAL = threading.local()
#: LPs solved and simplex iterations taken by the direct binding (for benchmarks).
COUNTS = {'lps': 0, 'iterations': 0}


class Basis:
    """
    A simplex basis with named rows: rows (r,) ids, n_col, HiGHS's own HighsBasis, statuses.

    Kept as HiGHS's object: handing it back unchanged (the same rows) costs
    nothing.  Reading its statuses in Python costs a millisecond (pybind
    makes an object per entry, a third of a warm LP's time around HiGHS's
    run, measured), so they are kept too, as codes from numpy arrays
    (:func:`_statuses`): status (col (n_col,), row (r,)) int8 codes of
    HighsBasisStatus.  status may be given as a function returning them,
    called once when they are first needed (most bases are handed back
    unchanged in the path brake, which never needs them).
    """

    def __init__(self, rows, n_col, highs_basis, status):
        self.rows = np.asarray(rows, dtype=int)
        self.n_col = n_col
        self.highs_basis = highs_basis
        self._status = status

    @property
    def status(self):
        """Return (col (n_col,), row (r,)) int8 status codes."""
        if callable(self._status):
            self._status = self._status()
        return self._status

    def on(self, rows, n_col, lb=None, start=None):
        """
        Return a HighsBasis for the rows (sorted ids) and n_col columns, or None (no fit).

        Columns past the basis's own are new ones appended (the smooth LP's
        jerk bounds): they start nonbasic at their lower bound lb[j] (at zero
        if free), and the new rows basic, which keeps one basic variable per
        row and, where the old LP's costs were zero, dual feasibility.
        start: None, or (columns, row ids) of a primal feasible start the
        caller knows: those new columns basic, those new rows nonbasic at
        their upper bound instead (as many of each).
        """
        if n_col < self.n_col:
            return None
        if n_col == self.n_col and np.array_equal(rows, self.rows):
            return self.highs_basis
        # One basic variable per row: a new row brings its slack and a row that left
        # basic took its own, but one that left at a bound leaves one too many (then
        # start cold).
        old_col, old_row = self.status
        pos = np.minimum(np.searchsorted(rows, self.rows), len(rows) - 1)
        kept = rows[pos] == self.rows
        if not kept.all() and np.any(old_row[~kept] != _BASIC):
            return None
        row_status = np.full(len(rows), _BASIC, dtype=np.int8)
        row_status[pos[kept]] = old_row[kept]
        col_status = old_col
        if n_col > self.n_col:
            lower = np.full(n_col, -np.inf) if lb is None else np.asarray(lb, dtype=float)
            col_status = np.concatenate([old_col, np.where(
                np.isfinite(lower[self.n_col:n_col]), _LOWER, _ZERO).astype(np.int8)])
            if start is not None:
                col_status[np.asarray(start[0], dtype=int)] = _BASIC
                row_status[np.searchsorted(rows, np.asarray(start[1], dtype=int))] = _UPPER
        out = _core.HighsBasis()
        out.col_status = _STATUS[col_status].tolist()
        out.row_status = _STATUS[row_status].tolist()
        out.valid = True
        # HiGHS factors an "alien" basis in setBasis to complete it where it is singular
        # (an LU thrown away, a tenth of a warm LP).  Rows added with their slacks basic
        # keep the last optimal basis nonsingular but for its changed coefficients: without
        # the LU the plans of bench/motion.py's 21 paths have their motion times within
        # 3e-10 % (17 the same bits; 19 more simplex iterations in 60,330), those of
        # bench/optimal_speed.py's 10 and 30 waypoints the same bits, of its 100 the same
        # motion time to 1e-6 s.  New columns (the smooth LP's start: up to 37 of its
        # basic columns singular, measured) or dropped rows keep it.
        out.alien = bool(n_col > self.n_col or not kept.all())
        return out


def _statuses(basic, x, r, lb, ub, lo, hi):
    """
    Return the (col, row) int8 status codes of HiGHS's optimal basis, from numpy arrays.

    basic: HiGHS's basic variables (getBasicVariables: a column j >= 0, a
    row i as -1 - i); x (n,) the columns' values, r (m,) the rows' (A x).
    A nonbasic variable is at its nearer bound (kLower, kUpper; kZero if
    free), a fixed one at kLower (its two bounds tie).  (HiGHS reports a
    fixed one at kUpper where its dual is negative; the plans are the same
    bits either way, measured on the bench's paths of 10-100 waypoints,
    and reading the duals costs a sixth of these statuses.)
    """
    out = []
    for value, low, high in ((x, lb, ub), (r, lo, hi)):
        code = np.where(np.abs(value - low) <= np.abs(value - high), _LOWER, _UPPER)
        code[np.isinf(low) & np.isinf(high)] = _ZERO
        out.append(code.astype(np.int8))
    out[0][basic[basic >= 0]] = _BASIC
    out[1][-1 - basic[basic < 0]] = _BASIC
    return tuple(out)


def solve(cost, A, lo, hi, lb, ub, iteration_limit, rows=None, basis=None, clean_up=True,
          start=None):
    """
    Return (x (n,) or None, Basis or None): min cost x, lo <= A x <= hi, lb <= x <= ub.

    A: sparse (r, n); infinite bounds allowed.  rows: (r,) sorted ids of
    A's rows in the caller's numbering (for the returned basis); basis: a
    Basis to start from (its rows mapped onto these), or None (a cold
    start, with presolve).  x is None unless HiGHS proves optimality within
    iteration_limit simplex iterations.  clean_up=False: an LP optimal only
    when scaled counts as unsolved (HiGHS's unscaled clean-up is skipped).
    start: None, or a primal feasible start of the columns and rows A has
    past the basis's (see :meth:`Basis.on`): then the primal simplex runs
    from it, and if that fails the dual one from the plain basis.
    """
    if not DIRECT:
        return _milp(cost, A, lo, hi, lb, ub, iteration_limit), None
    rows = np.arange(A.shape[0]) if rows is None else np.asarray(rows, dtype=int)
    highs, options = _highs_object()
    first = None if basis is None else basis.on(rows, A.shape[1], lb, start)
    primal = first is not None and start is not None and A.shape[1] > basis.n_col
    # Presolve would discard a starting basis (from scratch it halves the time); Devex
    # starts from unit weights where steepest edge would first compute its own.  HiGHS's
    # unscaled clean-up is not bounded by the iteration limit (measured: 20 s and 216
    # iterations on a warm-started LP of 2619 rows at point junctions of `optimal`, 0.1 s
    # without it); the path brake keeps it (without it one stop of bench/stopping.py took
    # 713 ms instead of 233).
    want = {'simplex_strategy': _DUAL, 'simplex_iteration_limit': int(iteration_limit),
            'simplex_unscaled_solution_strategy': 1 if clean_up else 0,
            'presolve': 'on' if first is None else 'off',
            'simplex_dual_edge_weight_strategy': _STEEPEST_EDGE if first is None else _DEVEX}
    if primal:
        # A feasible smooth LP takes the primal simplex 0.3-3.5 iterations per new
        # column from the start, an infeasible one (a back-off that fails) thousands in
        # its phase 1 where the dual simplex proves it in tens: past PRIMAL_PER_COLUMN
        # the dual one takes over.
        want['simplex_strategy'] = _PRIMAL
        want['simplex_iteration_limit'] = min(
            int(iteration_limit), PRIMAL_PER_COLUMN * (A.shape[1] - basis.n_col) + 50)
    _set_options(highs, options, want)
    if not (sparse.issparse(A) and A.format == 'csr'):
        A = sparse.csr_array(A)     # (a CSR matrix is taken as it is: scipy would check it)
    inf = _core.kHighsInf
    # The bounds as HiGHS holds them (infinities at its kHighsInf): the model's and the
    # statuses' (_statuses) alike.
    bounds = (np.maximum(lb, -inf), np.minimum(ub, inf), np.maximum(lo, -inf),
              np.minimum(hi, inf))
    highs.passModel(A.shape[1], A.shape[0], A.nnz, _ROWWISE, _MINIMIZE, 0.0,
                    np.asarray(cost, dtype=float), *bounds, A.indptr.astype(np.int32, copy=False),
                    A.indices.astype(np.int32, copy=False), A.data.astype(float, copy=False),
                    np.zeros(A.shape[1], dtype=np.int32))
    if first is not None and highs.setBasis(first) != _core.HighsStatus.kOk:
        primal = False
        _set_options(highs, options, {'presolve': 'on', 'simplex_strategy': _DUAL,
                                      'simplex_dual_edge_weight_strategy': _STEEPEST_EDGE})
    highs.run()
    COUNTS['lps'] += 1
    COUNTS['iterations'] += highs.getInfo().simplex_iteration_count
    if primal and highs.getModelStatus() != _core.HighsModelStatus.kOptimal:
        # The primal start did not get there (HiGHS left it unknown): the dual simplex
        # from the plain basis, as without a start.
        _set_options(highs, options, {'simplex_strategy': _DUAL,
                                      'simplex_iteration_limit': int(iteration_limit)})
        highs.setBasis(basis.on(rows, A.shape[1], lb))
        highs.run()
        COUNTS['lps'] += 1
        COUNTS['iterations'] += highs.getInfo().simplex_iteration_count
    if highs.getModelStatus() != _core.HighsModelStatus.kOptimal:
        return None, None
    x = np.array(highs.getSolution().col_value)
    # The basic variables now (the object's next model replaces them), the rest when a
    # later LP needs them (Basis.on).
    basic, kept = np.asarray(highs.getBasicVariables()[1]), x.copy()
    return x, Basis(rows, A.shape[1], highs.getBasis(),
                    lambda: _statuses(basic, kept, A @ kept, *bounds))


def _set_options(highs, options, want):
    """Set the options of want (name: value) on highs that differ from options, its record."""
    for name, value in want.items():
        if options.get(name) != value:
            highs.setOptionValue(name, value)
            options[name] = value


def _highs_object():
    """
    Return (this thread's HiGHS object, the record of the options solve set on it).

    Making one costs 0.4 ms, an eighth of a warm LP (measured); passModel
    replaces the model and its basis, and the plans are bit-identical to
    those with a new object per LP (the bench suite).  One per thread: the
    node may plan in several.  The options persist on the object, so solve
    sets only those that change (each call costs microseconds, a few
    percent of a warm LP's time around HiGHS's run).
    """
    highs = getattr(_LOCAL, 'highs', None)
    if highs is None:
        highs = _LOCAL.highs = _core._Highs()
        _LOCAL.options = {}
        _set_options(highs, _LOCAL.options, {
            'output_flag': False, 'primal_feasibility_tolerance': PRIMAL_TOLERANCE,
            'dual_feasibility_tolerance': DUAL_TOLERANCE})
    return highs, _LOCAL.options


def _milp(cost, A, lo, hi, lb, ub, iteration_limit):
    """Return the solution by scipy's milp (an LP when nothing is integral), or None."""
    options = {'primal_feasibility_tolerance': PRIMAL_TOLERANCE,
               'dual_feasibility_tolerance': DUAL_TOLERANCE, 'presolve': True,
               'simplex_iteration_limit': int(iteration_limit)}
    with warnings.catch_warnings():
        # milp passes HiGHS's own options on and warns that it does not know them.
        warnings.simplefilter('ignore', RuntimeWarning)
        res = milp(cost, constraints=LinearConstraint(A, lo, hi), bounds=Bounds(lb, ub),
                   options=options)
    if res.status != 0 or res.x is None:
        return None
    return res.x
