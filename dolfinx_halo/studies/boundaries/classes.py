"""What a radial steady state is, for the boundaries (see the package's docstring): its two test
functions, its class, a growth rate only where N and 2N cells agree on it, and what a confirming
solve reads."""

import numpy as np

TESTS = ("centre", "edge", "growth")
#: growth rates at N and 2N cells agree when they differ by at most this of max(1, |rate|)
SETTLED = 0.1


def test_functions(profile, params, d) -> tuple[float, float]:
    """(g_centre, g_edge) of a radial steady state's profile {r, A, e, V}."""
    r, A, V = profile["r"], profile["A"], profile["V"]
    i = int(np.argmax(r > 0))
    kappa = -V[i] / r[i]
    g_centre = 1.0 - d * kappa / params.Gamma
    c = np.polyfit(r[-5:] - 1.0, A[-5:], 4)
    return g_centre, float(c[3])


def state_class(g_centre, g_edge) -> str:
    return "centre" if g_centre < 0 else ("edge" if g_edge > 0 else "shell")


def settled_value(facts, test) -> float | None:
    """A test function's value; the growth rate only where N and 2N cells agree on it (in sign,
    and to SETTLED of max(1, |rate|)): the rates of a graded state come from a uniform mesh,
    and can depend on it (alpha 0.1, Gamma 10, V0 1.9 on 2 ranks: 0.61 and 28.6)."""
    if test != "growth":
        return facts[test]
    g, rough = facts["growth"], facts["growth_coarse"]
    settled = (np.isfinite(g) and np.isfinite(rough) and np.sign(g) == np.sign(rough)
               and abs(g - rough) <= SETTLED * max(1.0, abs(g), abs(rough)))
    return g if settled else None


def side_class(facts, test) -> str:
    """What a confirming solve reads: the class, or for the growth rate its sign."""
    if facts is None or (test == "growth" and settled_value(facts, test) is None):
        return "no steady state" if facts is None else "stability unsettled"
    if test == "growth":
        return "unstable" + (" (oscillatory)" if facts["oscillatory"] else "") if facts["growth"] > 0 else "stable"
    return facts["class"]
