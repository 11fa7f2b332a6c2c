"""Optimizers: a contract over the registry, and the GA against its definition (seed §4.1)."""

import importlib.util
import io
import sys

import numpy as np
import pytest

from tombo.optimizers import OPTIMIZERS, make
from tombo.optimizers.cmaes import CMAES, minimisation_values
from tombo.optimizers.ga import GA, SELECTIONS

pytestmark = pytest.mark.filterwarnings("error")

NEEDS = {"cmaes": "cma"}  # optimizer -> the optional module it needs
NAMES = [pytest.param(name, marks=pytest.mark.skipif(
    name in NEEDS and importlib.util.find_spec(NEEDS[name]) is None,
    reason=f"pip install {NEEDS.get(name)}")) for name in OPTIMIZERS]

D = 10
TARGET = np.linspace(-1.5, 1.5, D)


def sphere(x):
    """A concave test function, maximum 0 at TARGET."""
    return -np.sum((x - TARGET) ** 2, axis=1)


def sphere_with_failures(x):
    f = sphere(x)
    f[0], f[-1] = np.nan, -np.inf
    return f


def run(opt, state, generations, fitness=sphere):
    """Advance `generations`; returns (state, the candidates asked in each generation)."""
    asked = []
    for _ in range(generations):
        x, state = opt.ask(state)
        asked.append(x.copy())
        state = opt.tell(state, x, fitness(x))
    return state, asked


def same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


# --- the contract, for every registered optimizer -----------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", [0, 1])
def test_improves_on_a_concave_function(name, seed):
    opt = make(name, D)
    state, asked = run(opt, opt.init(seed), 50)
    told = np.concatenate(asked)
    first, genome, value = sphere(asked[0]).max(), *opt.best(state)
    assert first < -1.0 and value > -0.05 and value > 0.01 * first
    assert value == sphere(told).max() and same_bits(genome, told[np.argmax(sphere(told))])


@pytest.mark.parametrize("name", NAMES)
def test_deterministic_for_a_seed_and_independent_of_the_global_rng(name):
    opt = make(name, D)
    np.random.seed(1)
    before = np.random.get_state()
    _, a = run(opt, opt.init(7), 5)
    after = np.random.get_state()
    assert all(same_bits(u, v) for u, v in zip(before[1:], after[1:], strict=True))
    np.random.seed(2)  # another global state must change nothing
    _, b = run(make(name, D), make(name, D).init(7), 5)
    _, c = run(opt, opt.init(8), 5)
    assert all(same_bits(u, v) for u, v in zip(a, b, strict=True))
    assert all(x.dtype == np.float64 and x.shape == (opt.population, D) for x in a)
    assert all(not np.any(u == v) for u, v in zip(a, c, strict=True))


@pytest.mark.parametrize("name", NAMES)
def test_states_are_values(name):
    """ask/tell never change the state they get: a state can be branched and revisited."""
    opt = make(name, D)
    state, _ = run(opt, opt.init(3), 3)
    x, _ = opt.ask(state)
    assert not x.flags.writeable
    kept = opt.tell(state, x, sphere(x))
    opt.tell(state, x, -sphere(x))  # another branch from the same state
    _, branch = run(opt, kept, 2)
    _, straight = run(opt, opt.init(3), 6)
    assert all(same_bits(u, v) for u, v in zip(branch, straight[4:], strict=True))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("k", [0, 3])
def test_checkpoint_continues_bit_identically(name, k):
    opt = make(name, D, population=12)
    state, _ = run(opt, opt.init(5), k, sphere_with_failures)
    buffer = io.BytesIO()
    np.savez(buffer, **opt.state_to_arrays(state))
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as npz:
        arrays = {key: npz[key] for key in npz.files}
    fresh = make(name, D, population=12)  # as in a new process
    restored, after = run(fresh, fresh.state_from_arrays(arrays), 4, sphere_with_failures)
    uninterrupted, straight = run(opt, opt.init(5), k + 4, sphere_with_failures)
    assert all(same_bits(u, v) for u, v in zip(after, straight[k:], strict=True))
    assert same_bits(opt.best(restored)[0], opt.best(uninterrupted)[0])
    assert opt.best(restored)[1] == opt.best(uninterrupted)[1]
    with pytest.raises(ValueError, match="population"):
        make(name, D, population=13).state_from_arrays(arrays)


@pytest.mark.parametrize("name", NAMES)
def test_a_start_genome_begins_the_search_there(name):
    start = TARGET + 0.1
    opt = make(name, D, population=12, start=start, init_scale=0.01,
               **({"sigma0": 0.01} if name == "cmaes" else {}))
    state = opt.init(3)
    x, _ = opt.ask(state)
    assert np.abs(x - start).max() < 0.1  # drawn around the start (0.01 wide), not around 0
    if name == "ga":
        assert same_bits(x[0], start)  # the start itself is one of them
    else:
        assert same_bits(np.array(opt._synced(state).es.mean), start)
    # a checkpoint continues bit-identically; one of another start is refused (CMA-ES
    # replays from its first mean)
    state, _ = run(opt, state, 2)
    arrays = opt.state_to_arrays(state)
    fresh = make(name, D, population=12, start=start, init_scale=0.01,
                 **({"sigma0": 0.01} if name == "cmaes" else {}))
    assert same_bits(run(fresh, fresh.state_from_arrays(arrays), 1)[1][0],
                     run(opt, state, 1)[1][0])
    if name == "cmaes":
        other = make(name, D, population=12, start=start + 1.0, sigma0=0.01, init_scale=0.01)
        with pytest.raises(ValueError, match="another mean"):
            other.state_from_arrays(arrays)
    with pytest.raises(ValueError, match="start must be 10 finite genes"):
        make(name, D, population=12, start=np.zeros(D + 1))


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("failure", [np.nan, -np.inf])
def test_failed_individuals_are_the_worst(name, failure):
    opt = make(name, D, population=10)
    x, state = opt.ask(opt.init(0))
    f = sphere(x)
    order = np.argsort(-f)
    f[order[:2]] = failure  # the two that would be the best fail
    state = opt.tell(state, x, f)
    genome, value = opt.best(state)
    assert same_bits(genome, x[order[2]]) and value == f[order[2]]
    if name == "ga":  # elites (2) are the best that did not fail
        nxt, _ = opt.ask(state)
        assert same_bits(nxt[:2], x[order[2:4]])
    x, state = opt.ask(state)
    state = opt.tell(state, x, np.full(10, failure))
    assert opt.best(state)[1] == value  # a generation that all failed changes nothing
    with pytest.raises(ValueError, match=r"\+inf"):
        opt.tell(state, opt.ask(state)[0], np.full(10, np.inf))


@pytest.mark.parametrize("name", NAMES)
def test_bad_input_to_tell_and_init(name):
    opt = make(name, D, population=4)
    x, state = opt.ask(opt.init(0))
    with pytest.raises(ValueError, match="fitness must have shape"):
        opt.tell(state, x, np.zeros(3))
    with pytest.raises(ValueError, match="candidates must have shape"):
        opt.tell(state, x[:, :3], np.zeros(4))
    with pytest.raises(ValueError, match="seed"):
        opt.init(-1)


BAD = [("ga", {"population": 1}, "population"), ("ga", {"population": 2.5}, "population"),
       ("ga", {"population": True}, "population"), ("ga", {"crossover_rate": 1.5}, "crossover"),
       ("ga", {"crossover_rate": -0.1}, "crossover_rate"), ("ga", {"mutation_rate": 2.0}, "mut"),
       ("ga", {"mutation_rate": np.nan}, "mutation_rate"), ("ga", {"elites": 50}, "elites"),
       ("ga", {"elites": -1}, "elites"), ("ga", {"selection": "best"}, "tournament"),
       ("ga", {"tournament_size": 0}, "tournament_size"), ("ga", {"mutation": "flip"}, "gauss"),
       ("ga", {"mutation_sigma": 0.0}, "mutation_sigma"), ("ga", {"init": "cauchy"}, "init"),
       ("ga", {"init_scale": -1.0}, "init_scale"), ("ga", {"colour": 1}, "colour.*elites"),
       ("cmaes", {"population": 1}, "population"), ("cmaes", {"sigma0": -1.0}, "sigma0"),
       ("cmaes", {"x0": "ones"}, "zeros"), ("cmaes", {"popsize": 10}, "popsize.*sigma0")]


@pytest.mark.parametrize(("name", "params", "message"), BAD)
def test_bad_parameters_name_the_parameter(name, params, message):
    if name in NEEDS and importlib.util.find_spec(NEEDS[name]) is None:
        pytest.skip(f"pip install {NEEDS[name]}")
    with pytest.raises(ValueError, match=message):
        make(name, D, **params)


def test_unknown_optimizer_and_dimension():
    with pytest.raises(ValueError, match="'pso'.*ga, cmaes"):
        make("pso", D)
    with pytest.raises(ValueError, match="dim"):
        make("ga", 0)


# --- CMA-ES specifics ----------------------------------------------------------------------------

def test_cmaes_names_the_install_command_when_pycma_is_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)  # makes `import cma` fail
    with pytest.raises(ImportError, match=r"pip install 'tombo\[cmaes\]'"):
        CMAES(D)


def test_cmaes_failures_map_to_a_finite_worst():
    f = np.array([3.0, -np.inf, -1e300, 2.0, -np.inf])
    v = np.array(minimisation_values(f))
    assert np.all(np.isfinite(v)) and np.array_equal(v[[0, 2, 3]], -f[[0, 2, 3]])
    assert v[1] == v[4] and v[1] > v[[0, 2, 3]].max()
    assert minimisation_values(np.full(3, -np.inf)) == [0.0, 0.0, 0.0]


@pytest.mark.skipif(importlib.util.find_spec("cma") is None, reason="pip install cma")
def test_cmaes_is_silent_writes_no_files_and_wants_its_own_candidates(tmp_path, monkeypatch,
                                                                      capfd):
    monkeypatch.chdir(tmp_path)
    opt = make("cmaes", D)
    state, _ = run(opt, opt.init(0), 5)
    assert capfd.readouterr() == ("", "") and list(tmp_path.iterdir()) == []
    x, state = opt.ask(state)
    with pytest.raises(ValueError, match="candidates its ask returned"):
        opt.tell(state, x + 1.0, sphere(x))
    arrays = opt.state_to_arrays(state)
    arrays["mean"] = arrays["mean"] + 1.0  # as if replayed by another pycma
    with pytest.warns(RuntimeWarning, match="not bit-identical"):
        opt.state_from_arrays(arrays)


# --- the GA against its definition ---------------------------------------------------------------

def test_ga_elites_survive_unchanged():
    ga = GA(D, population=10, elites=3)
    x, state = ga.ask(ga.init(0))
    f = sphere(x)
    nxt, _ = ga.ask(ga.tell(state, x, f))
    assert same_bits(nxt[:3], x[np.argsort(-f)[:3]])
    # one individual did not fail: it is the only elite, and the only parent (roulette)
    ga = GA(D, population=10, elites=2, selection="roulette", crossover_rate=0.0,
            mutation_rate=0.0)
    f = np.full(10, -np.inf)
    f[4] = -1.0
    nxt, _ = ga.ask(ga.tell(state, x, f))
    assert same_bits(nxt, np.broadcast_to(x[4], x.shape))


@pytest.mark.parametrize("selection", list(SELECTIONS))
def test_ga_without_crossover_and_mutation_only_copies_parents(selection):
    ga = GA(D, population=20, elites=0, crossover_rate=0.0, mutation_rate=0.0,
            selection=selection)
    x, state = ga.ask(ga.init(0))
    f = sphere(x)
    f[:5] = -np.inf  # failed individuals are never parents (tournament: unless all entrants)
    rows = {row.tobytes() for row in x}
    finite_rows = {row.tobytes() for row in x[5:]}
    for _ in range(10):
        state = ga.tell(state, x, f)
        children, _ = ga.ask(state)
        assert all(child.tobytes() in rows for child in children)
        if selection != "tournament":
            assert all(child.tobytes() in finite_rows for child in children)


@pytest.mark.parametrize("mutation", ["gaussian", "uniform"])
def test_ga_mutates_each_gene_with_probability_0_05(mutation):
    """All parents zero and no crossover: a gene of a child is nonzero iff it was mutated."""
    population, dim, rate = 200, 50, 0.05
    ga = GA(dim, population=population, elites=0, crossover_rate=0.0, mutation=mutation)
    assert ga.params.mutation_rate == rate  # seed §4.1: 5 %
    zeros, state = np.zeros((population, dim)), ga.init(0)
    mutated, values = [], []
    for _ in range(5):
        state = ga.tell(state, zeros, np.zeros(population))
        children, _ = ga.ask(state)
        mutated.append(children != 0)
        values.append(children[children != 0])
    assert not np.array_equal(mutated[0], mutated[1])  # each generation draws afresh
    mutated, values = np.concatenate(mutated), np.concatenate(values)
    n = mutated.size
    assert abs(mutated.mean() - rate) < 5 * np.sqrt(rate * (1 - rate) / n)
    per_child = mutated.sum(axis=1)  # Binomial(dim, rate) if genes mutate independently
    assert 0.6 < per_child.var() / (dim * rate * (1 - rate)) < 1.4
    sigma = 0.3 if mutation == "gaussian" else 1.0  # the step, or the initial N(0, 1)
    assert abs(values.std() / sigma - 1) < 0.1 and abs(values.mean()) < 0.1 * sigma


@pytest.mark.parametrize("rate", [0.0, 0.9, 1.0])
def test_ga_one_point_crossover_is_a_prefix_and_a_suffix(rate):
    """Gene j of parent i holds 100 i + j, so a child shows where each gene came from."""
    population, dim = 100, 12
    ga = GA(dim, population=population, elites=0, crossover_rate=rate, mutation_rate=0.0)
    parents = 100.0 * np.arange(population)[:, None] + np.arange(dim)[None, :]
    state, switched, cuts = ga.init(0), 0, set()
    for _ in range(20):
        state = ga.tell(state, parents, np.zeros(population))
        children, _ = ga.ask(state)
        assert np.array_equal(children % 100, np.broadcast_to(np.arange(dim), children.shape))
        source = children // 100
        for ids in source:
            changes = np.flatnonzero(np.diff(ids)) + 1
            assert len(changes) <= 1  # one point: a prefix of one parent, a suffix of another
            if len(changes):
                switched += 1
                cuts.add(int(changes[0]))
    n = 20 * population
    expected = rate * (1 - 1 / population)  # equal fitness: the two parents are the same 1 %
    assert abs(switched / n - expected) < 5 * np.sqrt(max(expected * (1 - expected), 1e-9) / n)
    assert rate == 0 or cuts == set(range(1, dim))  # every cut 1..D-1 occurs


def test_ga_selection_frequencies_follow_their_definitions():
    """Draw many parents from 5 individuals; compare with each scheme's probabilities."""
    f = np.array([2.0, -np.inf, 5.0, 3.0, 1.0])
    order = np.argsort(np.argsort(f))  # 0 for the worst (the failed one) ... 4 for the best
    k, n = 3, 200_000
    expected = {
        # the best of k uniform draws with replacement: P(rank r wins) = ((r+1)^k - r^k) / P^k
        "tournament": ((order + 1.0) ** k - order ** k) / 5 ** k,
        # proportional to f - min finite f; the failed one 0
        "roulette": np.array([1.0, 0.0, 4.0, 2.0, 0.0]) / 7.0,
        # linear ranking over the 4 finite ones: weights 1..4; the failed one 0
        "rank": np.array([2.0, 0.0, 4.0, 3.0, 1.0]) / 10.0,
    }
    for name, select in SELECTIONS.items():
        picks = select(np.random.default_rng(0), f, n, k)
        freq = np.bincount(picks, minlength=5) / n
        p = expected[name]
        assert np.all(np.abs(freq - p) <= 5 * np.sqrt(p * (1 - p) / n) + 1e-12), name
