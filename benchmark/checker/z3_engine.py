"""The `z3` engine: the paper's encoding, in exact linear real arithmetic (QF_LRA).

For segment [a, b] and a closed convex obstacle P (counter-clockwise vertices v_i), the query

    x = ax + t (bx - ax),  y = ay + t (by - ay),  0 <= t <= 1,
    cross(v_{i+1} - v_i, (x, y) - v_i) >= 0   for every edge i of P

is satisfiable exactly when the segment meets P (touching included: the sets are closed), and a
model's (x, y) is a witness point of segment ∩ P. A waypoint's containment in the start set, the
goal set or the workspace is the same query with the point fixed to constants.

Every constant is built from the exact Fraction (`RealVal("p/q")`), so no float enters the
solver. The answer must not depend on the machine's speed, so z3 runs with a fixed random seed
and a resource limit (`rlimit`, counted in z3's own steps), never a wall-clock timeout. An
`unknown` answer raises `SolverError`: it is never read as "no collision".

For a disc robot of radius r > 0 (`radius_path_facts`) the twin of the exact engine's
clearance test is the same question asked without distances to vertices: is there a point
(x, y) of the segment and a point (u, v) of P with (x - u)^2 + (y - v)^2 <= r^2? The squared
distance makes it nonlinear real arithmetic (QF_NRA), which z3 decides completely with its
nlsat procedure (`SolverFor("QF_NRA")`). The disc around a waypoint p lies in the workspace
when no point (u, v) with (u - px)^2 + (v - py)^2 <= r^2 is strictly outside an edge: one
unsatisfiable query per edge. A model's pair is trusted only after an exact check that it lies
on the segment and in P within r; z3 decides, it does not measure, so these verdicts carry no
clearance figure (the exact engine's do).

z3 is imported here and nowhere else in hintbench.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import z3

from benchmark.checker.verdict import PathFacts, segments_of
from benchmark.errors import SolverError
from benchmark.geometry.polygon import Point, Polygon, contains_point
from benchmark.problems.model import Problem

# z3's deterministic work budget for one `check()` (z3 counts it per check, not per solver).
# The queries have three variables and a few half-planes and take a few hundred steps, so
# this bound only trips on a pathological input or a bug.
RLIMIT = 5_000_000
RANDOM_SEED = 0


def _const(value: Fraction) -> z3.ArithRef:
    """The exact rational as a z3 real constant (built from its "p/q" text, never a float)."""
    return z3.RealVal(f"{value.numerator}/{value.denominator}")


def _inside(polygon: Polygon, x: z3.ArithRef, y: z3.ArithRef) -> list[z3.BoolRef]:
    """(x, y) lies in every closed half-plane of the CCW polygon: cross(w - v, p - v) >= 0."""
    constraints = []
    for v, w in polygon.edges:
        ex, ey = w[0] - v[0], w[1] - v[1]
        constraints.append(_const(ex) * (y - _const(v[1])) - _const(ey) * (x - _const(v[0])) >= 0)
    return constraints


def _value(model: z3.ModelRef, var: z3.ArithRef) -> Fraction:
    """A variable's value in the model, as an exact Fraction."""
    val = model.eval(var, model_completion=True)
    if not z3.is_rational_value(val):
        raise SolverError(f"z3 gave the non-rational value {val} for {var}; it is no witness")
    return Fraction(val.numerator_as_long(), val.denominator_as_long())


class _Session:
    """One solver reused for every query of one call, each query inside push/pop."""

    def __init__(self, rlimit: int):
        self.solver = z3.SolverFor("QF_LRA")
        self.solver.set("random_seed", RANDOM_SEED)
        self.solver.set("rlimit", rlimit)
        self.t, self.x, self.y = z3.Reals("t x y")

    def _check(self, what: str) -> bool:
        result = self.solver.check()
        if result == z3.sat:
            return True
        if result == z3.unsat:
            return False
        raise SolverError(
            f"z3 could not decide {what} (unknown: {self.solver.reason_unknown()}); "
            "the verdict is undecided, not collision-free; the exact engine decides every case"
        )

    def point_in(self, point: Point, polygon: Polygon, what: str) -> bool:
        """Whether the fixed point lies in the closed polygon."""
        s = self.solver
        s.push()
        try:
            s.add(self.x == _const(point[0]), self.y == _const(point[1]))
            s.add(*_inside(polygon, self.x, self.y))
            return self._check(what)
        finally:
            s.pop()

    def segment_hits(
        self, a: Point, b: Point, obstacles: Sequence[Polygon], label: str
    ) -> list[tuple[int, Point]]:
        """(obstacle index, exact witness) for every obstacle the closed segment [a, b] meets."""
        s, t, x, y = self.solver, self.t, self.x, self.y
        hits: list[tuple[int, Point]] = []
        s.push()
        try:
            s.add(t >= 0, t <= 1)
            s.add(x == _const(a[0]) + t * _const(b[0] - a[0]))
            s.add(y == _const(a[1]) + t * _const(b[1] - a[1]))
            for o, obstacle in enumerate(obstacles):
                s.push()
                try:
                    s.add(*_inside(obstacle, x, y))
                    if self._check(f"whether {label} meets obstacle {o}"):
                        witness = (_value(s.model(), x), _value(s.model(), y))
                        _confirm_witness(a, b, obstacle, witness, label, o)
                        hits.append((o, witness))
                finally:
                    s.pop()
        finally:
            s.pop()
        return hits


def _confirm_witness(a: Point, b: Point, obstacle: Polygon, w: Point, label: str, o: int) -> None:
    """A model is only trusted after an exact check that it lies on the segment and in P."""
    on_line = (b[0] - a[0]) * (w[1] - a[1]) - (b[1] - a[1]) * (w[0] - a[0]) == 0
    in_box = (min(a[0], b[0]) <= w[0] <= max(a[0], b[0])
              and min(a[1], b[1]) <= w[1] <= max(a[1], b[1]))
    if not (on_line and in_box and contains_point(obstacle, w)):
        raise SolverError(f"z3's witness for {label} and obstacle {o} is not in both sets")


class _RadiusSession(_Session):
    """The disc robot's queries, in QF_NRA."""

    def __init__(self, rlimit: int, radius: Fraction):
        super().__init__(rlimit)
        self.solver = z3.SolverFor("QF_NRA")
        self.solver.set("random_seed", RANDOM_SEED)
        self.solver.set("rlimit", rlimit)
        self.u, self.v = z3.Reals("u v")
        self.rr = _const(radius * radius)
        self.radius = radius

    def _near(self, x: z3.ArithRef, y: z3.ArithRef) -> z3.BoolRef:
        dx, dy = x - self.u, y - self.v
        return dx * dx + dy * dy <= self.rr

    def segment_near(
        self, a: Point, b: Point, obstacles: Sequence[Polygon], label: str
    ) -> list[tuple[int, Point, Point]]:
        """(obstacle, segment point, obstacle point) for every obstacle within r of [a, b]."""
        s, t = self.solver, self.t
        x = _const(a[0]) + t * _const(b[0] - a[0])
        y = _const(a[1]) + t * _const(b[1] - a[1])
        out: list[tuple[int, Point, Point]] = []
        s.push()
        try:
            s.add(t >= 0, t <= 1)
            for o, obstacle in enumerate(obstacles):
                s.push()
                try:
                    s.add(*_inside(obstacle, self.u, self.v), self._near(x, y))
                    if self._check(f"whether {label} comes within r of obstacle {o}"):
                        m = s.model()
                        tv = _value(m, t)
                        on_segment = (a[0] + tv * (b[0] - a[0]), a[1] + tv * (b[1] - a[1]))
                        on_obstacle = (_value(m, self.u), _value(m, self.v))
                        _confirm_near(on_segment, on_obstacle, tv, obstacle, self.radius,
                                      label, o)
                        out.append((o, on_segment, on_obstacle))
                finally:
                    s.pop()
        finally:
            s.pop()
        return out

    def point_near(self, p: Point, polygon: Polygon, what: str) -> bool:
        """Whether the closed disc around p meets the closed polygon."""
        s = self.solver
        s.push()
        try:
            s.add(*_inside(polygon, self.u, self.v), self._near(_const(p[0]), _const(p[1])))
            return self._check(what)
        finally:
            s.pop()

    def disc_inside(self, p: Point, polygon: Polygon, what: str) -> bool:
        """Whether the closed disc around p lies in the closed convex polygon: no point of the
        disc is strictly outside any edge."""
        s = self.solver
        for v, w in polygon.edges:
            ex, ey = w[0] - v[0], w[1] - v[1]
            s.push()
            try:
                s.add(self._near(_const(p[0]), _const(p[1])))
                s.add(_const(ex) * (self.v - _const(v[1])) - _const(ey) * (self.u - _const(v[0]))
                      < 0)
                if self._check(what):
                    return False
            finally:
                s.pop()
        return True


def _confirm_near(on_segment: Point, on_obstacle: Point, t: Fraction, obstacle: Polygon,
                  radius: Fraction, label: str, o: int) -> None:
    """A model's pair is trusted only after an exact check of what it claims."""
    dx, dy = on_segment[0] - on_obstacle[0], on_segment[1] - on_obstacle[1]
    if not (0 <= t <= 1 and contains_point(obstacle, on_obstacle)
            and dx * dx + dy * dy <= radius * radius):
        raise SolverError(f"z3's pair for {label} and obstacle {o} is not within r of both sets")


def _ends(session: _Session, problem: Problem, path: Sequence[Point]) -> tuple[bool, bool]:
    """Whether the first waypoint is in the start set and the last in the goal set (the
    centre's condition, for a point and a disc robot alike)."""
    return (session.point_in(path[0], problem.init, "whether waypoint 0 is in the start set"),
            session.point_in(path[-1], problem.goal,
                             f"whether waypoint {len(path) - 1} is in the goal set"))


def radius_path_facts(
    problem: Problem, path: Sequence[Point], workspace_check: bool, radius: Fraction, *,
    rlimit: int = RLIMIT
) -> PathFacts:
    """The z3 engine's facts for a disc robot of `radius` > 0 (the exact engine's meaning)."""
    session = _RadiusSession(rlimit, radius)
    starts_in_init, ends_in_goal = _ends(session, problem, path)
    if workspace_check:
        inside_ws = [
            session.disc_inside(p, problem.workspace,
                                f"whether the disc at waypoint {i} is in the workspace")
            for i, p in enumerate(path)
        ]
    else:
        inside_ws = [True] * len(path)
    near = [
        session.segment_near(a, b, problem.obstacles, f"segment {s}")
        for s, (a, b) in enumerate(segments_of(path))
    ]
    first_point_collides = any(
        session.point_near(path[0], obstacle, f"whether the disc at waypoint 0 meets obstacle {o}")
        for o, obstacle in enumerate(problem.obstacles)
    )
    hits = [[(o, on_segment) for o, on_segment, _ in seg] for seg in near]
    clearances: list[list[tuple[Fraction | None, Point]]] = [
        [(None, on_obstacle) for _, _, on_obstacle in seg] for seg in near]
    return PathFacts(starts_in_init, ends_in_goal, inside_ws, hits, first_point_collides,
                     clearances=clearances, radius=radius)


def path_facts(
    problem: Problem, path: Sequence[Point], workspace_check: bool, *, rlimit: int = RLIMIT
) -> PathFacts:
    """The z3 engine's primitive facts about `path` (same meaning as the exact engine's)."""
    session = _Session(rlimit)
    starts_in_init, ends_in_goal = _ends(session, problem, path)
    if workspace_check:
        inside_ws = [
            session.point_in(p, problem.workspace, f"whether waypoint {i} is in the workspace")
            for i, p in enumerate(path)
        ]
    else:
        inside_ws = [True] * len(path)
    hits = [
        session.segment_hits(a, b, problem.obstacles, f"segment {s}")
        for s, (a, b) in enumerate(segments_of(path))
    ]
    # The first waypoint as a point (a zero-length segment); the same as hits[0] for a
    # single-waypoint path, but recomputed so the fact never depends on the path's shape.
    first_point_collides = any(
        session.point_in(path[0], obstacle, f"whether waypoint 0 lies in obstacle {o}")
        for o, obstacle in enumerate(problem.obstacles)
    )
    return PathFacts(starts_in_init, ends_in_goal, inside_ws, hits, first_point_collides)


__all__ = ["RLIMIT", "path_facts", "radius_path_facts"]
