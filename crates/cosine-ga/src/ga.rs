//! The genetic algorithm itself (docs/PAPER.md §4): roulette selection, single-point crossover,
//! bit-flip mutation, adaptive probabilities, best-feasible-seen result.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::config::{MAX_GENE_SLOTS, MAX_GENES};
use crate::{Adaptation, Aggregate, DurationOracle, Encoding, GaConfig, GaError, Penalty, Verdict};

/// Statistics of one evaluated population.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenerationStats {
    /// Largest fitness in the population (1/s).
    pub best_fitness: f64,
    /// Mean fitness of the population (1/s).
    pub mean_fitness: f64,
    /// Number of feasible individuals.
    pub feasible: usize,
    /// Duration `h` (s) of the best feasible individual seen so far in the run, if any.
    pub best_so_far: Option<f64>,
}

/// The best feasible individual of a run: the one with the smallest duration `h` seen
/// (the first one seen among equals).
#[derive(Debug, Clone, PartialEq)]
pub struct Best {
    /// Its decoded durations, one per gene (s).
    pub durations: Vec<f64>,
    /// Its genes as grid integers, one per gene (bit `bits - 1` is the first bit `x_1`).
    pub bits: Vec<u64>,
    /// Its fitness `1/max(h, step)` (1/s).
    pub fitness: f64,
    /// Its duration `h` (s): the max (or sum, see [`Aggregate`]) of `durations`.
    pub duration: f64,
}

/// Why a run stopped. Stopping is a result, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Termination {
    /// All configured generations were bred and evaluated.
    GenerationLimit,
    /// The next generation would have exceeded [`GaConfig::oracle_budget`].
    OracleBudget,
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Best feasible individual seen; `None` when no evaluated individual was feasible.
    pub best: Option<Best>,
    /// Oracle calls made, counted by the GA.
    pub oracle_calls: u64,
    /// Why the run stopped.
    pub termination: Termination,
    /// One entry per evaluated population: `history[0]` is the random initial population,
    /// `history[g]` the population after `g` generations.
    pub history: Vec<GenerationStats>,
}

/// Runs the GA to completion: the initial population, then `config.generations` bred and
/// evaluated generations (or fewer if the oracle budget runs out).
///
/// # Errors
/// [`GaError`] when the configuration is invalid, the oracle's `genes()` is 0 or too large,
/// `population · genes` is above [`MAX_GENE_SLOTS`] ([`GaError::GeneSlots`], checked before
/// allocating), or the oracle returns a NaN or negative miss.
pub fn run(config: &GaConfig, oracle: &dyn DurationOracle) -> Result<Outcome, GaError> {
    let mut ga = Ga::new(config, oracle)?;
    let mut history = Vec::with_capacity(config.generations + 1);
    history.push(ga.stats());
    let mut termination = Termination::GenerationLimit;
    for _ in 0..config.generations {
        if let Some(budget) = config.oracle_budget
            && ga.oracle_calls() + ga.calls_per_generation() > budget
        {
            termination = Termination::OracleBudget;
            break;
        }
        history.push(ga.step()?);
    }
    Ok(Outcome {
        best: ga.best(),
        oracle_calls: ga.oracle_calls(),
        termination,
        history,
    })
}

/// 2^-53: turns the top 53 bits of a `u64` into a uniform `f64` in `[0, 1)`.
const UNIT_F64: f64 = 1.0 / (1u64 << 53) as f64;
/// Law-table entry of the below-average values (the values of every individual under fixed
/// probabilities).
const LOW: usize = 0;
/// 2^32: scale of the alias table's 32-bit coin thresholds.
const U32_SCALE: f64 = 4_294_967_296.0;
/// Slots of the direct-mapped cache from fitness value to law-table entry (a power of two; a
/// miss or a collision only costs one more evaluation of the law, never a different value).
const LAW_CACHE: usize = 64;
/// Odd 64-bit constant (2^64 / golden ratio) of the law cache's multiplicative hash.
const LAW_HASH: u64 = 0x9E37_79B9_7F4A_7C15;
/// Empty-slot key of the law cache: a NaN bit pattern, never the bits of a fitness value.
const NO_KEY: u64 = u64::MAX;
/// Extra cache slot, outside the hash range, that always maps to [`LOW`] (key [`LOW_KEY`]):
/// below-average individuals are looked up there, so the lookup needs no branch on the
/// comparison with the average.
const LOW_SLOT: usize = LAW_CACHE;
/// Key of [`LOW_SLOT`]: another NaN bit pattern, so never a fitness value's bits.
const LOW_KEY: u64 = u64::MAX - 1;
/// [`MAX_BITS`](crate::MAX_BITS) as an array length.
const MAX_BITS_USIZE: usize = crate::config::MAX_BITS as usize;

/// The gene grid of an [`Encoding`] with its derived constants precomputed.
#[derive(Debug, Clone, Copy)]
struct Grid {
    /// `2^bits - 1`, the largest gene integer.
    mask: u64,
    /// Shortest duration (s).
    t0: f64,
    /// Longest duration (s).
    tf: f64,
    /// Grid step (s).
    step: f64,
}

impl Grid {
    fn new(encoding: &Encoding) -> Self {
        Grid {
            mask: encoding.max_integer(),
            t0: encoding.t0,
            tf: encoding.tf,
            step: encoding.step(),
        }
    }

    /// [`Encoding::decode`] with the step precomputed (same arithmetic, same result, s).
    /// `n < 2^52` (at most [`MAX_BITS`](crate::MAX_BITS) bits), so converting it through
    /// `i64` is exact, like the direct (and slower) `u64` conversion.
    fn decode(&self, n: u64) -> f64 {
        let n = n & self.mask;
        if n == self.mask {
            self.tf
        } else {
            self.t0 + self.step * n as i64 as f64
        }
    }
}

/// One slot of the roulette wheel (Walker's alias table): the slot keeps itself when the low
/// 32 bits of the draw are below `keep`, else it yields its alias. `pick = [alias, slot]`,
/// indexed by the coin: a load, where a choice between the two would compile to a branch.
#[derive(Debug, Clone, Copy)]
struct AliasSlot {
    keep: u64,
    pick: [usize; 2],
}

/// The adaptation law's values at one fitness value (this generation's `f_avg`, `f_max`).
#[derive(Debug, Clone, Copy, Default)]
struct Law {
    /// Crossover probability.
    pc: f64,
    /// Mutation probability per bit.
    pm: f64,
    /// `(1 - pm)^bits`: probability of no flip in a gene (`Binomial(bits, pm)` at 0); only
    /// meaningful for `0 < pm < 1`.
    pmf0: f64,
    /// `pm / (1 - pm)`, the binomial recurrence's odds; only meaningful for `0 < pm < 1`.
    odds: f64,
}

/// A GA in progress, for stepping one generation at a time (the bench, a custom stopping
/// rule). Owns all its buffers: [`Ga::step`] does not allocate.
pub struct Ga<'o> {
    oracle: &'o dyn DurationOracle,
    encoding: Encoding,
    grid: Grid,
    adaptation: Adaptation,
    elitism: bool,
    aggregate: Aggregate,
    penalty: Penalty,
    genes: usize,
    population: usize,
    h_max: f64,
    rng: ChaCha8Rng,
    /// Current population, `population × genes` grid integers, individual-major.
    pop: Vec<u64>,
    /// The next population while it is bred.
    next: Vec<u64>,
    fitness: Vec<f64>,
    feasible: Vec<bool>,
    /// Roulette wheel over `fitness` as Walker's alias table.
    wheel: Vec<AliasSlot>,
    /// Scratch of the alias construction (scaled weights, small and large work lists).
    alias_weight: Vec<f64>,
    alias_small: Vec<usize>,
    alias_large: Vec<usize>,
    scratch: Vec<f64>,
    best_bits: Vec<u64>,
    best_durations: Vec<f64>,
    best_h: f64,
    best_fitness: f64,
    has_best: bool,
    calls: u64,
    generation: usize,
    stats: GenerationStats,
    /// This generation's law values: entry [`LOW`] for below-average fitness, then one entry
    /// per fitness value not found in `cache` (at most one per individual, so
    /// `population + 1` entries always suffice). Entries are never overwritten within a
    /// generation.
    laws: Vec<Law>,
    /// Entries of `laws` in use.
    laws_len: usize,
    /// Per individual of the current population, its entry in `laws` (set at the start of
    /// each generation, so the law is looked up once per individual, not once per selection).
    law_index: Vec<u32>,
    /// Direct-mapped cache: fitness bits ([`NO_KEY`] if empty) and their entry in `laws`,
    /// plus [`LOW_SLOT`].
    cache_key: [u64; LAW_CACHE + 1],
    cache_law: [u32; LAW_CACHE + 1],
    /// `(bits - k)/(k + 1)` for `k < bits`: the binomial recurrence's ratios.
    binomial_step: [f64; MAX_BITS_USIZE],
}

impl core::fmt::Debug for Ga<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Ga")
            .field("generation", &self.generation)
            .field("oracle_calls", &self.calls)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl<'o> Ga<'o> {
    /// Validates `config`, draws and evaluates the random initial population.
    ///
    /// # Errors
    /// As [`run`].
    pub fn new(config: &GaConfig, oracle: &'o dyn DurationOracle) -> Result<Self, GaError> {
        config.validate()?;
        let genes = oracle.genes();
        if !(1..=MAX_GENES).contains(&genes) {
            return Err(GaError::Genes {
                value: genes,
                min: 1,
                max: MAX_GENES,
            });
        }
        let population = config.population;
        // Both factors are bounded (2^20 · 2^16), so the product cannot overflow a `usize`
        // on 64-bit targets; `checked_mul` covers smaller ones.
        if population
            .checked_mul(genes)
            .is_none_or(|slots| slots > MAX_GENE_SLOTS)
        {
            return Err(GaError::GeneSlots {
                population,
                genes,
                max: MAX_GENE_SLOTS,
            });
        }
        let encoding = config.encoding;
        let h_max = match config.aggregate {
            Aggregate::Max => encoding.tf,
            Aggregate::Sum => encoding.tf * genes as f64,
        };
        let mut ga = Ga {
            oracle,
            encoding,
            grid: Grid::new(&encoding),
            adaptation: config.adaptation,
            elitism: config.elitism,
            aggregate: config.aggregate,
            penalty: config.penalty,
            genes,
            population,
            h_max,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            pop: vec![0; population * genes],
            next: vec![0; population * genes],
            fitness: vec![0.0; population],
            feasible: vec![false; population],
            wheel: (0..population)
                .map(|i| AliasSlot {
                    keep: u64::MAX,
                    pick: [i, i],
                })
                .collect(),
            alias_weight: vec![0.0; population],
            alias_small: vec![0; population],
            alias_large: vec![0; population],
            scratch: vec![0.0; genes],
            best_bits: vec![0; genes],
            best_durations: vec![0.0; genes],
            best_h: f64::INFINITY,
            best_fitness: 0.0,
            has_best: false,
            calls: 0,
            generation: 0,
            laws: vec![Law::default(); population + 1],
            laws_len: 0,
            law_index: vec![0; population],
            cache_key: [NO_KEY; LAW_CACHE + 1],
            cache_law: [0; LAW_CACHE + 1],
            binomial_step: core::array::from_fn(|k| {
                let n = encoding.bits as usize;
                if k < n {
                    (n - k) as f64 / (k + 1) as f64
                } else {
                    0.0
                }
            }),
            stats: GenerationStats {
                best_fitness: 0.0,
                mean_fitness: 0.0,
                feasible: 0,
                best_so_far: None,
            },
        };
        let mask = ga.grid.mask;
        for x in &mut ga.pop {
            *x = ga.rng.next_u64() & mask;
        }
        let feasible = ga.evaluate_from(0)?;
        ga.stats = ga.summarise(feasible);
        Ok(ga)
    }

    /// Statistics of the current population.
    #[must_use]
    pub fn stats(&self) -> GenerationStats {
        self.stats
    }

    /// Generations bred so far (0 right after [`Ga::new`]).
    #[must_use]
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Oracle calls so far.
    #[must_use]
    pub fn oracle_calls(&self) -> u64 {
        self.calls
    }

    /// Oracle calls one [`Ga::step`] makes: the population, less the elite (not re-evaluated).
    #[must_use]
    pub fn calls_per_generation(&self) -> u64 {
        (self.population - usize::from(self.elitism)) as u64
    }

    /// The best feasible individual seen so far (allocates the returned vectors).
    #[must_use]
    pub fn best(&self) -> Option<Best> {
        self.has_best.then(|| Best {
            durations: self.best_durations.clone(),
            bits: self.best_bits.clone(),
            fitness: self.best_fitness,
            duration: self.best_h,
        })
    }

    /// Breeds and evaluates one generation; returns its statistics. Does not allocate.
    ///
    /// # Errors
    /// [`GaError::OracleMiss`] when the oracle returns a NaN or negative miss.
    pub fn step(&mut self) -> Result<GenerationStats, GaError> {
        let g = self.genes;
        let f_max = self.stats.best_fitness;
        let f_avg = self.stats.mean_fitness;

        self.build_wheel();
        self.assign_laws(f_avg, f_max);

        let mut filled = 0;
        let (mut elite_fitness, mut elite_feasible) = (0.0, false);
        if self.elitism {
            let e = argmax(&self.fitness);
            self.next[..g].copy_from_slice(&self.pop[e * g..(e + 1) * g]);
            elite_fitness = self.fitness[e];
            elite_feasible = self.feasible[e];
            filled = 1;
        }
        self.breed(filled);
        core::mem::swap(&mut self.pop, &mut self.next);

        let mut feasible = 0;
        let start = usize::from(self.elitism);
        if self.elitism {
            // The elite is copied with its score: no second oracle call.
            self.fitness[0] = elite_fitness;
            self.feasible[0] = elite_feasible;
            feasible += usize::from(elite_feasible);
        }
        feasible += self.evaluate_from(start)?;
        self.generation += 1;
        self.stats = self.summarise(feasible);
        Ok(self.stats)
    }

    fn summarise(&self, feasible: usize) -> GenerationStats {
        let mut best = 0.0_f64;
        let mut sum = 0.0;
        for &f in &self.fitness {
            best = max_of(best, f);
            sum += f;
        }
        GenerationStats {
            best_fitness: best,
            mean_fitness: sum / self.population as f64,
            feasible,
            best_so_far: self.has_best.then_some(self.best_h),
        }
    }

    /// Evaluates individuals `start..` of the current population: decodes each, asks the
    /// oracle, stores its fitness and feasibility, and updates the best-so-far record.
    /// Returns how many were feasible. Borrows the fields it needs separately, so the loop
    /// keeps them in registers.
    fn evaluate_from(&mut self, start: usize) -> Result<usize, GaError> {
        let Ga {
            oracle,
            grid,
            aggregate,
            penalty,
            genes,
            h_max,
            pop,
            fitness,
            feasible,
            scratch,
            best_bits,
            best_durations,
            best_h,
            best_fitness,
            has_best,
            calls,
            ..
        } = self;
        let (grid, h_max) = (*grid, *h_max);
        let infeasible_flat = 1.0 / h_max;
        let mut count = 0;
        let individuals = pop.chunks_exact(*genes).zip(fitness.iter_mut());
        for ((chromosome, fit), ok) in individuals.zip(feasible.iter_mut()).skip(start) {
            let mut h = 0.0_f64;
            match aggregate {
                Aggregate::Max => {
                    for (t, &n) in scratch.iter_mut().zip(chromosome) {
                        *t = grid.decode(n);
                        h = max_of(h, *t);
                    }
                }
                Aggregate::Sum => {
                    for (t, &n) in scratch.iter_mut().zip(chromosome) {
                        *t = grid.decode(n);
                        h += *t;
                    }
                }
            }
            *calls += 1;
            match oracle.evaluate(scratch) {
                Verdict::Feasible => {
                    // Durations below one grid step (only h = 0 on a grid starting at 0)
                    // score as one step: finite, and the best record still prefers the
                    // smaller h.
                    *fit = 1.0 / max_of(h, grid.step);
                    *ok = true;
                    count += 1;
                    if h < *best_h {
                        *best_h = h;
                        *best_fitness = *fit;
                        *has_best = true;
                        best_bits.copy_from_slice(chromosome);
                        best_durations.copy_from_slice(scratch);
                    }
                }
                Verdict::Infeasible { miss } => {
                    if miss.is_nan() || miss < 0.0 {
                        return Err(GaError::OracleMiss {
                            miss,
                            durations: scratch.clone(),
                        });
                    }
                    *fit = match penalty {
                        Penalty::Flat => infeasible_flat,
                        Penalty::Graded => 1.0 / (h_max * (1.0 + miss)),
                    };
                    *ok = false;
                }
            }
        }
        Ok(count)
    }

    /// Fills `next[filled..]` with children of the current population: pairs of roulette
    /// parents, single-point crossover with the pair's `pc`, bit-flip mutation with each
    /// child's `pm` (the child of `(a, b)` carries a's leading bits and a's law values).
    /// Borrows the fields it needs separately, so the hot loop keeps them in registers.
    fn breed(&mut self, filled: usize) {
        let Ga {
            rng,
            pop,
            next,
            fitness,
            wheel,
            laws,
            law_index,
            binomial_step,
            genes,
            grid,
            encoding,
            ..
        } = self;
        let (g, bits, mask) = (*genes, encoding.bits as usize, grid.mask);
        let total_bits = g * bits;
        let mut children = next[filled * g..].chunks_exact_mut(g);
        while let Some(child_a) = children.next() {
            let a = select(wheel, rng);
            let b = select(wheel, rng);
            let (ma, mb) = (law_index[a] as usize, law_index[b] as usize);
            // pc of the pair = pc at the larger parent fitness (both laws depend on f only).
            let pc = laws[choose(fitness[a] >= fitness[b], ma, mb)].pc;
            let cut = if unit(rng) < pc && total_bits > 1 {
                1 + below(rng, total_bits as u64 - 1) as usize
            } else {
                0
            };
            let (pa, pb) = (&pop[a * g..(a + 1) * g], &pop[b * g..(b + 1) * g]);
            crossover(child_a, pa, pb, cut, bits, mask);
            mutate(child_a, &laws[ma], rng, binomial_step, bits, mask);
            if let Some(child_b) = children.next() {
                crossover(child_b, pb, pa, cut, bits, mask);
                mutate(child_b, &laws[mb], rng, binomial_step, bits, mask);
            }
        }
    }

    /// Sets `law_index` for the whole current population (this generation's `f_avg`,
    /// `f_max`): entry [`LOW`] below the average (and for everybody under fixed
    /// probabilities), else the entry of the individual's fitness value, computed at its
    /// first occurrence. The values are pure functions of the fitness, so sharing them
    /// between individuals changes no result.
    fn assign_laws(&mut self, f_avg: f64, f_max: f64) {
        self.laws_len = 0;
        self.cache_key = [NO_KEY; LAW_CACHE + 1];
        self.cache_key[LOW_SLOT] = LOW_KEY;
        self.cache_law[LOW_SLOT] = LOW as u32;
        // Entry 0: below-average fitness (the same values for every such individual, and for
        // every individual under fixed probabilities).
        let low = self.law_fill(f64::NEG_INFINITY, f_avg, f_max);
        debug_assert_eq!(low, LOW);
        let fixed = matches!(self.adaptation, Adaptation::Fixed { .. });
        for i in 0..self.population {
            let f = self.fitness[i];
            let bits = f.to_bits();
            let hashed =
                (bits.wrapping_mul(LAW_HASH) >> (64 - LAW_CACHE.trailing_zeros())) as usize;
            // Below the average (or under fixed probabilities) look up LOW_SLOT, which always
            // matches: selects, not a branch. The one branch is taken only at the first
            // occurrence of an above-average value.
            let low = (f < f_avg) | fixed;
            let (slot, key) = (
                choose(low, LOW_SLOT, hashed),
                choose_u64(low, LOW_KEY, bits),
            );
            if self.cache_key[slot] != key {
                let m = self.law_fill(f, f_avg, f_max);
                self.cache_key[slot] = key;
                // m <= population <= MAX_POPULATION < u32::MAX.
                self.cache_law[slot] = m as u32;
            }
            self.law_index[i] = self.cache_law[slot];
        }
    }

    /// Computes the law's values at `f` and appends them to `laws` (within its preallocated
    /// `population + 1` entries: one for [`LOW`], at most one per individual).
    fn law_fill(&mut self, f: f64, f_avg: f64, f_max: f64) -> usize {
        let m = self.laws_len;
        self.laws_len += 1;
        let (pc, pm) = self.adaptation.probabilities(f, f_avg, f_max);
        let (pmf0, odds) = if pm > 0.0 && pm < 1.0 {
            (powu(1.0 - pm, self.encoding.bits), pm / (1.0 - pm))
        } else {
            (0.0, 0.0)
        };
        self.laws[m] = Law { pc, pm, pmf0, odds };
        m
    }

    /// [`crossover`] of `pop[a]` and `pop[b]` into `next[slot]` (for the unit tests).
    #[cfg(test)]
    fn write_child(&mut self, slot: usize, a: usize, b: usize, cut: usize) {
        let g = self.genes;
        crossover(
            &mut self.next[slot * g..(slot + 1) * g],
            &self.pop[a * g..(a + 1) * g],
            &self.pop[b * g..(b + 1) * g],
            cut,
            self.encoding.bits as usize,
            self.grid.mask,
        );
    }

    /// [`mutate`] of `next[slot]` with law entry `m` (for the unit tests).
    #[cfg(test)]
    fn mutate(&mut self, slot: usize, m: usize) {
        let g = self.genes;
        mutate(
            &mut self.next[slot * g..(slot + 1) * g],
            &self.laws[m],
            &mut self.rng,
            &self.binomial_step,
            self.encoding.bits as usize,
            self.grid.mask,
        );
    }

    /// [`select`] on the current wheel (for the unit tests).
    #[cfg(test)]
    fn select(&mut self) -> usize {
        select(&self.wheel, &mut self.rng)
    }

    /// Builds the roulette wheel over the current fitness (all finite and `>= 0` by
    /// construction) as an alias table (Vose's method, `O(population)`, no allocation: the
    /// work lists are preallocated). A zero or non-finite total gives a uniform wheel.
    fn build_wheel(&mut self) {
        let p = self.population;
        let total: f64 = self.fitness.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            for slot in &mut self.wheel {
                slot.keep = u64::MAX;
            }
            return;
        }
        let scale = p as f64 / total;
        let (small, large) = (&mut self.alias_small[..p], &mut self.alias_large[..p]);
        let (weight, wheel) = (&mut self.alias_weight[..p], &mut self.wheel[..p]);
        let (mut ns, mut nl) = (0, 0);
        for (i, (&f, w)) in self.fitness.iter().zip(weight.iter_mut()).enumerate() {
            *w = f * scale;
            // Written to both lists, kept in one (ns + nl = i, so both indices are < p).
            let is_small = *w < 1.0;
            small[ns] = i;
            large[nl] = i;
            ns += usize::from(is_small);
            nl += usize::from(!is_small);
        }
        // Each round settles one small slot: at most `p` rounds.
        while ns > 0 && nl > 0 {
            ns -= 1;
            let s = small[ns];
            let l = large[nl - 1];
            // weight[s] < 1, so its scaled value is below 2^32 and `as u32` truncates it
            // exactly like `as u64` (and converts faster).
            wheel[s].keep = u64::from((weight[s] * U32_SCALE) as u32);
            wheel[s].pick[0] = l;
            weight[l] -= 1.0 - weight[s];
            // l moves from the large list to the small one when its weight drops below 1;
            // `small[ns]` was just vacated, so writing it unconditionally is harmless.
            let moves = weight[l] < 1.0;
            small[ns] = l;
            ns += usize::from(moves);
            nl -= usize::from(moves);
        }
        // Leftovers (weight 1 up to rounding) keep themselves.
        for &i in small[..ns].iter().chain(large[..nl].iter()) {
            wheel[i].keep = u64::MAX;
        }
    }
}

/// `if c { a } else { b }` for an unpredictable `c`, by masking (typically compiled to a
/// conditional move or plain arithmetic, not a branch).
#[inline(always)]
fn choose(c: bool, a: usize, b: usize) -> usize {
    let mask = usize::from(c).wrapping_neg();
    (a & mask) | (b & !mask)
}

/// [`choose`] for `u64`.
#[inline(always)]
fn choose_u64(c: bool, a: u64, b: u64) -> u64 {
    let mask = u64::from(c).wrapping_neg();
    (a & mask) | (b & !mask)
}

/// `a.max(b)` for values that are never NaN (fitness and durations): the same result,
/// without the NaN handling of [`f64::max`].
#[inline(always)]
fn max_of(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// Roulette (fitness-proportional) selection from one 64-bit draw: the high 32 bits pick
/// a slot of the alias `wheel` uniformly, the low 32 bits its coin (probabilities resolved
/// to 2^-32).
#[inline(always)]
fn select(wheel: &[AliasSlot], rng: &mut ChaCha8Rng) -> usize {
    let x = rng.next_u64();
    let slot = (((x >> 32) * wheel.len() as u64) >> 32) as usize;
    let AliasSlot { keep, pick } = &wheel[slot];
    pick[usize::from((x & 0xFFFF_FFFF) < *keep)]
}

/// Uniform `f64` in `[0, 1)` from the top 53 bits of one `u64` draw.
#[inline(always)]
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * UNIT_F64
}

/// Uniform integer in `0..n` (`n >= 1`) by the multiply-high method (bias below 2^-32 for
/// the sizes used here).
#[inline(always)]
fn below(rng: &mut ChaCha8Rng, n: u64) -> u64 {
    ((u128::from(rng.next_u64()) * u128::from(n)) >> 64) as u64
}

/// Writes into `child` the first `cut` bits of `pa` (genes in order, each most significant
/// bit first) followed by the remaining bits of `pb`: single-point crossover. `cut = 0`
/// means no crossover: a plain copy of `pa`. `cut < genes · bits`; all three slices hold
/// the same number of genes, each below `mask = 2^bits - 1`.
#[inline(always)]
fn crossover(child: &mut [u64], pa: &[u64], pb: &[u64], cut: usize, bits: usize, mask: u64) {
    if let ([c], [a], [b]) = (&mut *child, pa, pb) {
        // The common case of one gene, without slicing: the low `bits - cut` bits come
        // from b (none when cut = 0).
        let tail = if cut == 0 {
            0
        } else {
            (1u64 << (bits - cut)) - 1
        };
        *c = (a & !tail & mask) | (b & tail);
        return;
    }
    if cut == 0 {
        copy_genes(child, pa);
        return;
    }
    let gene = cut / bits;
    let offset = cut % bits; // leading bits of `gene` taken from a
    let tail = (1u64 << (bits - offset)) - 1; // low bits from b
    copy_genes(&mut child[..gene], &pa[..gene]);
    child[gene] = (pa[gene] & !tail & mask) | (pb[gene] & tail);
    copy_genes(&mut child[gene + 1..], &pb[gene + 1..]);
}

/// Bit-flip mutation of `child`: each of the `bits` bits of each gene flips independently
/// with probability `law.pm`. Sampled exactly that way, but cheaply: per gene, the number of
/// flips `k ~ Binomial(bits, pm)` by sequential inversion of one uniform draw, then `k`
/// distinct positions uniformly by Floyd's algorithm (exactly `k` draws).
#[inline(always)]
fn mutate(
    child: &mut [u64],
    law: &Law,
    rng: &mut ChaCha8Rng,
    binomial_step: &[f64; MAX_BITS_USIZE],
    bits: usize,
    mask: u64,
) {
    if law.pm <= 0.0 {
        return;
    }
    if law.pm >= 1.0 {
        for x in child {
            *x ^= mask;
        }
        return;
    }
    let n = bits;
    for x in child {
        let u = unit(rng);
        let (mut pmf, mut acc, mut k) = (law.pmf0, law.pmf0, 0);
        while k < n && u >= acc {
            // P(k + 1) = P(k) (n - k)/(k + 1) pm/(1 - pm)
            pmf *= law.odds * binomial_step[k];
            acc += pmf;
            k += 1;
        }
        if k == 0 {
            continue;
        }
        let mut flip = 0u64;
        for j in (n - k)..n {
            let bit = 1u64 << below(rng, j as u64 + 1);
            flip |= if flip & bit != 0 { 1 << j } else { bit };
        }
        *x ^= flip;
    }
}

/// `dst.copy_from_slice(src)` for the few genes of a chromosome: a plain loop, cheaper than
/// a `memcpy` call at these lengths (typically 0 or 1).
fn copy_genes(dst: &mut [u64], src: &[u64]) {
    for (d, &s) in dst.iter_mut().zip(src) {
        *d = s;
    }
}

/// `x^n` by squaring (at most 6 rounds for `n <= 52`).
fn powu(mut x: f64, mut n: u32) -> f64 {
    let mut acc = 1.0;
    while n > 0 {
        if n & 1 == 1 {
            acc *= x;
        }
        x *= x;
        n >>= 1;
    }
    acc
}

fn argmax(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feasible everywhere: fitness is 1/h, so the population has spread.
    struct Always(usize);
    impl DurationOracle for Always {
        fn genes(&self) -> usize {
            self.0
        }
        fn evaluate(&self, _: &[f64]) -> Verdict {
            Verdict::Feasible
        }
    }

    /// Regression: population = MAX_POPULATION with MAX_GENES genes (each inside its own
    /// limit) tried to allocate 2^36 u64 (512 GiB) and aborted the process.
    #[test]
    fn gene_slots_population_times_genes_is_bounded_before_allocating() {
        let config = GaConfig {
            population: crate::MAX_POPULATION,
            generations: 0,
            ..GaConfig::paper()
        };
        let e = run(&config, &Always(MAX_GENES)).unwrap_err();
        assert_eq!(
            e,
            GaError::GeneSlots {
                population: crate::MAX_POPULATION,
                genes: MAX_GENES,
                max: MAX_GENE_SLOTS,
            }
        );
        let text = e.to_string();
        assert!(text.contains("population = 1048576"), "{text}");
        assert!(text.contains("genes() = 65536"), "{text}");
        assert!(text.contains(&MAX_GENE_SLOTS.to_string()), "{text}");
        // One slot over the limit is rejected, the limit itself is accepted (checked with a
        // small population so the accepted case stays cheap).
        let small = GaConfig {
            population: 2,
            generations: 0,
            ..GaConfig::paper()
        };
        let over = Ga::new(&small, &Always(MAX_GENE_SLOTS / 2 + 1));
        assert!(
            matches!(over, Err(GaError::Genes { .. })),
            "genes() limit first"
        );
        let at = GaConfig {
            population: MAX_GENE_SLOTS / MAX_GENES,
            ..small.clone()
        };
        assert!(Ga::new(&at, &Always(MAX_GENES)).is_ok());
        let above = GaConfig {
            population: MAX_GENE_SLOTS / MAX_GENES + 1,
            ..small
        };
        assert!(matches!(
            Ga::new(&above, &Always(MAX_GENES)),
            Err(GaError::GeneSlots { .. })
        ));
    }

    /// The binomial-count + Floyd sampler flips each bit independently with probability pm:
    /// per-position rates and the pair rate match pm and pm^2.
    #[test]
    fn mutation_flips_each_bit_with_probability_pm() {
        const DRAWS: usize = 200_000;
        for pm in [0.01, 0.08, 0.5, 0.93] {
            let config = GaConfig {
                adaptation: Adaptation::Fixed { pc: 0.0, pm },
                ..GaConfig::paper()
            };
            let oracle = Always(2);
            let mut ga = Ga::new(&config, &oracle).unwrap();
            let m = ga.law_fill(1.0, 1.0, 1.0);
            let bits = ga.encoding.bits as usize;
            let mut per_bit = vec![0usize; 2 * bits];
            let mut pair = 0usize;
            for _ in 0..DRAWS {
                ga.next[..2].fill(0);
                ga.mutate(0, m);
                for (gene, &x) in ga.next[..2].iter().enumerate() {
                    for (j, count) in per_bit[gene * bits..(gene + 1) * bits]
                        .iter_mut()
                        .enumerate()
                    {
                        *count += ((x >> j) & 1) as usize;
                    }
                }
                pair += ((ga.next[0] & 1) & (ga.next[0] >> 8 & 1)) as usize;
            }
            // 5 standard deviations of a binomial proportion.
            let sd = (pm * (1.0 - pm) / DRAWS as f64).sqrt();
            for (j, &c) in per_bit.iter().enumerate() {
                let rate = c as f64 / DRAWS as f64;
                assert!((rate - pm).abs() < 5.0 * sd, "pm {pm} bit {j}: rate {rate}");
            }
            let p2 = pm * pm;
            let sd2 = (p2 * (1.0 - p2) / DRAWS as f64).sqrt();
            let rate2 = pair as f64 / DRAWS as f64;
            assert!(
                (rate2 - p2).abs() < 5.0 * sd2,
                "pm {pm}: pair rate {rate2} vs {p2}"
            );
        }
    }

    /// The alias wheel selects in proportion to fitness (and uniformly at zero total).
    #[test]
    fn roulette_selects_in_proportion_to_fitness() {
        const DRAWS: usize = 300_000;
        let oracle = Always(1);
        let config = GaConfig {
            population: 5,
            ..GaConfig::paper()
        };
        let mut ga = Ga::new(&config, &oracle).unwrap();
        for weights in [
            [1.0, 2.0, 3.0, 4.0, 0.0],
            [0.0; 5],
            [5.0, 0.1, 0.1, 0.1, 0.1],
        ] {
            ga.fitness.copy_from_slice(&weights);
            ga.build_wheel();
            let mut counts = [0usize; 5];
            for _ in 0..DRAWS {
                counts[ga.select()] += 1;
            }
            let total: f64 = weights.iter().sum();
            for (i, &c) in counts.iter().enumerate() {
                let p = if total > 0.0 { weights[i] / total } else { 0.2 };
                let sd = (p * (1.0 - p) / DRAWS as f64).sqrt().max(1e-9);
                let rate = c as f64 / DRAWS as f64;
                assert!(
                    (rate - p).abs() <= 5.0 * sd,
                    "{weights:?} slot {i}: {rate} vs {p}"
                );
            }
        }
    }

    #[test]
    fn single_point_crossover_takes_the_head_of_a_and_the_tail_of_b() {
        let config = GaConfig {
            encoding: Encoding {
                bits: 4,
                t0: 0.0,
                tf: 1.0,
            },
            ..GaConfig::paper()
        };
        let oracle = Always(3);
        let mut ga = Ga::new(&config, &oracle).unwrap();
        ga.pop[..3].copy_from_slice(&[0b1111, 0b1111, 0b1111]);
        ga.pop[3..6].copy_from_slice(&[0b0000, 0b0000, 0b0000]);
        // Cut after 6 bits: gene 0 from a, the first 2 bits (MSBs) of gene 1 from a, rest from b.
        ga.write_child(0, 0, 1, 6);
        assert_eq!(&ga.next[..3], &[0b1111, 0b1100, 0b0000]);
        ga.write_child(1, 1, 0, 6);
        assert_eq!(&ga.next[3..6], &[0b0000, 0b0011, 0b1111]);
        ga.write_child(0, 0, 1, 4);
        assert_eq!(&ga.next[..3], &[0b1111, 0b0000, 0b0000]);
        ga.write_child(0, 0, 1, 0);
        assert_eq!(&ga.next[..3], &[0b1111, 0b1111, 0b1111]);
    }
}
