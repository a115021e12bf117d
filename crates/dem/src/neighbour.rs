//! Neighbour search: a cell grid over the small grains plus a Verlet skin.
//!
//! The list is a half list in compressed-row form: row `i` holds the
//! partners `j > i` (internal indices, sorted) whose distance is below
//! `r_i + r_j + skin`. It is rebuilt when some body may have moved more than
//! `skin / 2` since the last build (bound: the sum over steps of the largest
//! speed times dt), so no contact can be missed in between.
//!
//! Cells are sized for the small grains (`2 r_max + skin`), so a big body
//! (the wheel, 12.5 grain diameters) would make them huge; big bodies are
//! therefore kept out of the grid. Big bodies are stored last; every small
//! grain tests the few big bodies directly (O(N B) per rebuild for B big
//! bodies, a handful of flops each), and big bodies test each other.
//! Pairs of two fixed grains are never listed.
//!
//! The list is kept at two levels. The cell search (the costly part)
//! makes the *wide* list, with the skin above. The force pass runs over a
//! *contact* list taken from it: the pairs closer than
//! `r_i + r_j + contact_skin`, with a smaller skin. The contact list is
//! refreshed from the wide list (one distance per listed pair) when some
//! body may have moved more than `contact_skin / 2`, and the cell search
//! is redone only at such a refresh, when some body may have moved more
//! than `(skin - contact_skin) / 2` since it last ran: every pair closer
//! than `r_i + r_j + contact_skin` at a refresh is then still in the wide
//! list. Why: with the skin a Verlet list needs to rebuild rarely (a
//! quarter of a diameter), about 40 % of a settled bed's listed pairs do
//! not touch, and the force pass paid the square root, the division and
//! the force law for every one of them. The contact list holds the same
//! touching pairs in the same order, so the forces (sums of the same
//! terms in the same order, skipped pairs adding exact zeros) do not
//! depend on the contact skin or on when either list was rebuilt. With
//! `contact_skin = skin` there is one level, as before.
//!
//! Tangential-spring history is keyed by the pair and carried across
//! rebuilds of the contact list by merging the old and new sorted rows.
//!
//! For the chunked force pass (see `contact`) the list also records the
//! *deferred* bodies: those that are the second member of a pair whose first
//! member lies in another chunk, with those cross-chunk slots in increasing
//! slot order.

use rayon::prelude::*;

use crate::error::DemError;

/// Neighbour list with history and per-pair force output.
#[derive(Debug, Default, Clone)]
pub(crate) struct NeighbourList {
    /// Row starts, `n + 1` entries.
    pub start: Vec<u32>,
    /// First member of each pair (redundant with `start`, for flat loops).
    pub pi: Vec<u32>,
    /// Second member of each pair.
    pub pj: Vec<u32>,
    /// Tangential spring elongation of each pair (m), along `t = (-n_y, n_x)`
    /// with `n` pointing from `i` to `j`.
    pub hist: Vec<f64>,
    /// Normal dashpot coefficient of each pair (kg/s), from its reduced mass.
    pub damping: Vec<f64>,
    /// Per pair: force on `i` (x, y) and the signed tangential force.
    pub out: Vec<[f64; 3]>,
    /// Per body: has cross-chunk incoming slots.
    pub deferred: Vec<bool>,
    /// Deferred bodies, increasing.
    pub def: Vec<u32>,
    /// Starts of each deferred body's cross-chunk slots (`def.len() + 1`).
    pub def_start: Vec<u32>,
    /// Cross-chunk slots, grouped by deferred body, increasing within.
    pub def_slots: Vec<u32>,
    /// Upper bound on any body's displacement since the contact list was
    /// last refreshed (m): the sum over steps of the largest drift speed
    /// times dt. Cheaper than comparing positions with a copy, and
    /// conservative.
    pub moved_bound_m: f64,
    /// Row starts of the wide list (the cell search's, `n + 1` entries).
    pub wide_start: Vec<u32>,
    /// Second members of the wide list's pairs.
    pub wide_pj: Vec<u32>,
    /// The same bound since the last cell search (m).
    pub wide_moved_bound_m: f64,
    /// Number of cell searches so far.
    pub builds: u64,
    /// Number of contact-list refreshes so far (each search is one too).
    pub refreshes: u64,
    /// Whether the list matches the current bodies (false forces a build).
    pub valid: bool,
}

/// What the builder needs to know about the bodies.
pub(crate) struct BuildInput<'a> {
    pub pos: &'a [[f64; 2]],
    pub radius: &'a [f64],
    pub fixed: &'a [bool],
    /// Inverse masses for the reduced mass (0 for fixed bodies).
    pub inv_mass: &'a [f64],
    /// `c = damping_factor * sqrt(m_eff k_n)`.
    pub damping_factor: f64,
    pub k_n: f64,
    pub ids: &'a [u32],
    /// Bodies `[0, n_small)` are grains in the grid, `[n_small, n)` big bodies.
    pub n_small: usize,
    pub length_m: f64,
    /// Skin of the wide list (the cell search).
    pub skin_m: f64,
    /// Skin of the contact list, at most `skin_m`.
    pub contact_skin_m: f64,
    pub parallel: bool,
}

struct Grid {
    ncx: usize,
    ncy: usize,
    cw: f64,
    ch: f64,
    y0: f64,
    cell_start: Vec<u32>,
    items: Vec<u32>,
    /// Per cell column: holds a grain that is not fixed. An immobile
    /// grain (fixed, or frozen by the active zone) with no such column
    /// next to it can only pair with big bodies, so its cell search is
    /// skipped: with the active zone the rebuild then costs little for the
    /// frozen bulk of a long bed.
    col_mobile: Vec<bool>,
}

impl Grid {
    #[inline]
    fn coords(&self, x: f64, y: f64) -> (usize, usize) {
        let cx = ((x / self.cw).max(0.0) as usize).min(self.ncx - 1);
        let cy = (((y - self.y0) / self.ch).max(0.0) as usize).min(self.ncy - 1);
        (cx, cy)
    }

    fn new(inp: &BuildInput<'_>) -> Result<Grid, DemError> {
        let ns = inp.n_small;
        let rmax = inp.radius[..ns].iter().copied().fold(0.0_f64, f64::max);
        let cell = (2.0 * rmax + inp.skin_m).max(f64::MIN_POSITIVE);
        let ncx = ((inp.length_m / cell).floor() as usize).max(1);
        let cw = inp.length_m / ncx as f64;
        let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in inp.pos[..ns].iter().enumerate() {
            if p[1] < ymin {
                ymin = p[1];
                imin = i;
            }
            if p[1] > ymax {
                ymax = p[1];
                imax = i;
            }
        }
        if ns == 0 {
            ymin = 0.0;
            ymax = 0.0;
        }
        let span = ymax - ymin;
        let ncy_f = (span / cell).floor() + 1.0;
        let max_cells = (16 * ns + 4096) as f64;
        if !ncy_f.is_finite() || ncy_f * ncx as f64 > max_cells {
            let i = if (ymax - inp.pos[imin][1]).abs() > 0.0 && ymax.is_finite() {
                imax
            } else {
                imin
            };
            return Err(DemError::Escaped {
                grain_id: inp.ids[i],
                y_m: inp.pos[i][1],
            });
        }
        let ncy = ncy_f as usize;
        let mut g = Grid {
            ncx,
            ncy,
            cw,
            ch: cell,
            y0: ymin,
            cell_start: vec![0; ncx * ncy + 1],
            items: vec![0; ns],
            col_mobile: vec![false; ncx],
        };
        // Counting sort of the small grains into column-major cells.
        let mut cell_of = Vec::with_capacity(ns);
        for (k, p) in inp.pos[..ns].iter().enumerate() {
            let (cx, cy) = g.coords(p[0], p[1]);
            let c = cx * ncy + cy;
            cell_of.push(c as u32);
            if !inp.fixed[k] {
                g.col_mobile[cx] = true;
            }
            g.cell_start[c + 1] += 1;
        }
        for c in 0..ncx * ncy {
            g.cell_start[c + 1] += g.cell_start[c];
        }
        let mut fill = g.cell_start.clone();
        for (i, &c) in cell_of.iter().enumerate() {
            let slot = &mut fill[c as usize];
            g.items[*slot as usize] = i as u32;
            *slot += 1;
        }
        Ok(g)
    }
}

/// Minimum-image difference `b - a` on a periodic axis.
#[inline(always)]
pub(crate) fn min_image(d: f64, length: f64, half: f64) -> f64 {
    if d > half {
        d - length
    } else if d < -half {
        d + length
    } else {
        d
    }
}

struct RowChunk {
    counts: Vec<u32>,
    js: Vec<u32>,
    hist: Vec<f64>,
}

/// The previous contact list's row starts, partners and springs.
type OldRows<'a> = (&'a [u32], &'a [u32], &'a [f64]);

/// Appends to `hist` the spring of each pair of row `i` (`row`, sorted)
/// from the old list, zero for a pair that was not in it.
fn carry_history(row: &[u32], i: usize, old: Option<OldRows<'_>>, hist: &mut Vec<f64>) {
    let Some((os, opj, oh)) = old else {
        hist.extend(std::iter::repeat_n(0.0, row.len()));
        return;
    };
    let (s, e) = (os[i] as usize, os[i + 1] as usize);
    let (mut k, orow) = (0usize, &opj[s..e]);
    for &j in row {
        while k < orow.len() && orow[k] < j {
            k += 1;
        }
        if k < orow.len() && orow[k] == j {
            hist.push(oh[s + k]);
        } else {
            hist.push(0.0);
        }
    }
}

/// Rows `[a, a + counts.len())` given as counts and partners, with their
/// history.
fn with_history(counts: Vec<u32>, js: Vec<u32>, old: Option<OldRows<'_>>, a: usize) -> RowChunk {
    let mut hist = Vec::with_capacity(js.len());
    let mut off = 0usize;
    for (r, &cnt) in counts.iter().enumerate() {
        let row = &js[off..off + cnt as usize];
        carry_history(row, a + r, old, &mut hist);
        off += cnt as usize;
    }
    RowChunk { counts, js, hist }
}

/// Rows per job of the parallel list builds.
const BUILD_CHUNK: usize = 2048;

/// Runs `make` on every block of [`BUILD_CHUNK`] rows, in parallel or not.
fn by_chunks<T: Send>(n: usize, parallel: bool, make: impl Fn(usize, usize) -> T + Sync) -> Vec<T> {
    let nchunks = n.div_ceil(BUILD_CHUNK);
    let job = |c: usize| make(c * BUILD_CHUNK, ((c + 1) * BUILD_CHUNK).min(n));
    if parallel {
        (0..nchunks).into_par_iter().map(job).collect()
    } else {
        (0..nchunks).map(job).collect()
    }
}

impl NeighbourList {
    /// Brings the list up to date for the current positions: refreshes the
    /// contact list from the wide list, after a new cell search if the list
    /// is not valid or some body may have moved more than
    /// `(skin - contact_skin) / 2` since the last one (see the module
    /// docs). Keeps the tangential history of pairs that stay listed.
    pub fn build(&mut self, inp: &BuildInput<'_>) -> Result<(), DemError> {
        let n = inp.pos.len();
        if inp.contact_skin_m >= inp.skin_m {
            // One level (the default with the active zone): the cell
            // search's rows are the contact list, made in the same pass as
            // their history, and no wide list is kept.
            let grid = Grid::new(inp)?;
            self.wide_start = Vec::new();
            self.wide_pj = Vec::new();
            self.builds += 1;
            self.refresh_with(inp, |old, a, b| {
                let (counts, js) = search_rows(inp, &grid, a, b);
                with_history(counts, js, old, a)
            });
            return Ok(());
        }
        let stale = !self.valid
            || self.wide_start.len() != n + 1
            || self.wide_moved_bound_m > 0.5 * (inp.skin_m - inp.contact_skin_m);
        if stale {
            self.search(inp)?;
        }
        let (wide_start, wide_pj) = (
            std::mem::take(&mut self.wide_start),
            std::mem::take(&mut self.wide_pj),
        );
        let wide = (&wide_start[..], &wide_pj[..]);
        self.refresh_with(inp, |old, a, b| contact_rows(inp, wide, old, a, b));
        (self.wide_start, self.wide_pj) = (wide_start, wide_pj);
        Ok(())
    }

    /// The cell search: the wide list.
    fn search(&mut self, inp: &BuildInput<'_>) -> Result<(), DemError> {
        let n = inp.pos.len();
        let grid = Grid::new(inp)?;
        let rows = by_chunks(n, inp.parallel, |a, b| search_rows(inp, &grid, a, b));
        let total: usize = rows.iter().map(|(_, js)| js.len()).sum();
        let mut start = Vec::with_capacity(n + 1);
        let mut pj = Vec::with_capacity(total);
        start.push(0u32);
        for (counts, js) in &rows {
            for &cnt in counts {
                let s = *start.last().unwrap_or(&0);
                start.push(s + cnt);
            }
            pj.extend_from_slice(js);
        }
        self.wide_start = start;
        self.wide_pj = pj;
        self.wide_moved_bound_m = 0.0;
        self.builds += 1;
        Ok(())
    }

    /// The contact list from rows that `make` gives for each block of rows
    /// (with the history carried over from the previous contact list, which
    /// it is given), and the chunked pass's bookkeeping.
    fn refresh_with(
        &mut self,
        inp: &BuildInput<'_>,
        make: impl Fn(Option<OldRows<'_>>, usize, usize) -> RowChunk + Sync,
    ) {
        let n = inp.pos.len();
        let old_ok = self.valid_shape(n);
        let old_start = std::mem::take(&mut self.start);
        let old_pj = std::mem::take(&mut self.pj);
        let old_hist = std::mem::take(&mut self.hist);
        let old = if old_ok {
            Some((&old_start[..], &old_pj[..], &old_hist[..]))
        } else {
            None
        };
        let chunks = by_chunks(n, inp.parallel, |a, b| make(old, a, b));

        let total: usize = chunks.iter().map(|c| c.js.len()).sum();
        let mut start = Vec::with_capacity(n + 1);
        let mut pi = Vec::with_capacity(total);
        let mut pj = Vec::with_capacity(total);
        let mut hist = Vec::with_capacity(total);
        let mut damping = Vec::with_capacity(total);
        start.push(0u32);
        let mut i = 0u32;
        for c in &chunks {
            for &cnt in &c.counts {
                let s = *start.last().unwrap_or(&0);
                start.push(s + cnt);
                pi.extend(std::iter::repeat_n(i, cnt as usize));
                i += 1;
            }
            pj.extend_from_slice(&c.js);
            hist.extend_from_slice(&c.hist);
        }
        for (&i, &j) in pi.iter().zip(&pj) {
            let w = inp.inv_mass[i as usize] + inp.inv_mass[j as usize];
            damping.push(inp.damping_factor * (inp.k_n / w).sqrt());
        }

        // Deferred bodies and their cross-chunk slots, in slot order.
        let chunk_of = |k: usize| k / crate::contact::CHUNK;
        let mut count = vec![0u32; n];
        for (&i, &j) in pi.iter().zip(&pj) {
            if chunk_of(i as usize) != chunk_of(j as usize) {
                count[j as usize] += 1;
            }
        }
        let deferred: Vec<bool> = count.iter().map(|&c| c > 0).collect();
        let def: Vec<u32> = (0..n as u32).filter(|&j| deferred[j as usize]).collect();
        let mut def_start = Vec::with_capacity(def.len() + 1);
        def_start.push(0u32);
        let mut offset_of = vec![0u32; n];
        for &j in &def {
            let s0 = *def_start.last().unwrap_or(&0);
            offset_of[j as usize] = s0;
            def_start.push(s0 + count[j as usize]);
        }
        let mut def_slots = vec![0u32; *def_start.last().unwrap_or(&0) as usize];
        for (k, (&i, &j)) in pi.iter().zip(&pj).enumerate() {
            if chunk_of(i as usize) != chunk_of(j as usize) {
                let o = &mut offset_of[j as usize];
                def_slots[*o as usize] = k as u32;
                *o += 1;
            }
        }

        self.start = start;
        self.pi = pi;
        self.pj = pj;
        self.hist = hist;
        self.damping = damping;
        self.out.clear();
        self.out.resize(total, [0.0; 3]);
        self.deferred = deferred;
        self.def = def;
        self.def_start = def_start;
        self.def_slots = def_slots;
        self.moved_bound_m = 0.0;
        self.refreshes += 1;
        self.valid = true;
    }

    fn valid_shape(&self, n: usize) -> bool {
        self.start.len() == n + 1 && self.pj.len() == self.hist.len()
    }

    /// Slot of pair `(i, j)` with `i < j`, if listed.
    pub fn find(&self, i: usize, j: usize) -> Option<usize> {
        let (a, b) = (self.start[i] as usize, self.start[i + 1] as usize);
        self.pj[a..b].binary_search(&(j as u32)).ok().map(|k| a + k)
    }
}

/// Cell search for rows `[a, b)`: per row, the count and the sorted
/// partners `j > i` closer than `r_i + r_j + skin`.
fn search_rows(inp: &BuildInput<'_>, grid: &Grid, a: usize, b: usize) -> (Vec<u32>, Vec<u32>) {
    let n = inp.pos.len();
    let ns = inp.n_small;
    let l = inp.length_m;
    let half = 0.5 * l;
    let skin = inp.skin_m;
    let mut counts = Vec::with_capacity(b - a);
    let mut js = Vec::with_capacity((b - a) * 4);
    let mut row: Vec<u32> = Vec::with_capacity(32);
    for i in a..b {
        row.clear();
        let [xi, yi] = inp.pos[i];
        let ri = inp.radius[i];
        let fi = inp.fixed[i];
        let test = |j: usize, row: &mut Vec<u32>| {
            if fi && inp.fixed[j] {
                return;
            }
            let [xj, yj] = inp.pos[j];
            let dx = min_image(xj - xi, l, half);
            let dy = yj - yi;
            let cut = ri + inp.radius[j] + skin;
            if dx * dx + dy * dy < cut * cut {
                row.push(j as u32);
            }
        };
        if i < ns {
            let (cx, cy) = grid.coords(xi, yi);
            let ncx = grid.ncx;
            let mut cols = [cx, usize::MAX, usize::MAX];
            if ncx >= 3 {
                // Periodic neighbours by comparison, not `%`: an integer
                // division per row was a sixth of the search's time.
                cols[1] = if cx == 0 { ncx - 1 } else { cx - 1 };
                cols[2] = if cx + 1 == ncx { 0 } else { cx + 1 };
            } else if ncx == 2 {
                cols[1] = 1 - cx;
            }
            let r0 = cy.saturating_sub(1);
            let r1 = (cy + 1).min(grid.ncy - 1);
            let search = !fi || cols.iter().any(|&c| c != usize::MAX && grid.col_mobile[c]);
            for &col in cols.iter().filter(|&&c| search && c != usize::MAX) {
                let c0 = col * grid.ncy + r0;
                let c1 = col * grid.ncy + r1;
                let (s, e) = (
                    grid.cell_start[c0] as usize,
                    grid.cell_start[c1 + 1] as usize,
                );
                for &j in &grid.items[s..e] {
                    let j = j as usize;
                    if j > i {
                        test(j, &mut row);
                    }
                }
            }
            for j in ns..n {
                test(j, &mut row);
            }
        } else {
            for j in i + 1..n {
                test(j, &mut row);
            }
        }
        row.sort_unstable();
        counts.push(row.len() as u32);
        js.extend_from_slice(&row);
    }
    (counts, js)
}

/// Contact-list rows `[a, b)`: the wide list's pairs closer than
/// `r_i + r_j + contact_skin`, each with its spring from the old contact
/// list (zero for a new pair).
fn contact_rows(
    inp: &BuildInput<'_>,
    (wide_start, wide_pj): (&[u32], &[u32]),
    old: Option<OldRows<'_>>,
    a: usize,
    b: usize,
) -> RowChunk {
    let l = inp.length_m;
    let half = 0.5 * l;
    let skin = inp.contact_skin_m;
    let mut out = RowChunk {
        counts: Vec::with_capacity(b - a),
        js: Vec::with_capacity((b - a) * 3),
        hist: Vec::with_capacity((b - a) * 3),
    };
    let mut row: Vec<u32> = Vec::with_capacity(32);
    for i in a..b {
        let wide_row = &wide_pj[wide_start[i] as usize..wide_start[i + 1] as usize];
        if wide_row.is_empty() {
            out.counts.push(0);
            continue;
        }
        row.clear();
        let [xi, yi] = inp.pos[i];
        let ri = inp.radius[i];
        for &j in wide_row {
            let [xj, yj] = inp.pos[j as usize];
            let dx = min_image(xj - xi, l, half);
            let dy = yj - yi;
            let cut = ri + inp.radius[j as usize] + skin;
            if dx * dx + dy * dy < cut * cut {
                row.push(j);
            }
        }
        // Already sorted: a filtered sorted row.
        out.counts.push(row.len() as u32);
        out.js.extend_from_slice(&row);
        carry_history(&row, i, old, &mut out.hist);
    }
    out
}
