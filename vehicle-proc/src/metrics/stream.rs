//! The run metrics computed one sample at a time, in memory bounded by the metric definitions'
//! windows instead of the run's length (a 100 000 s run reserved 40 GB for its series).
//!
//! [`MetricsStream`] gives the [`Metrics`] of [`super::compute_with_dampers`] (the batch
//! definition, which stays the reference of every closed-form test):
//! * **exactly** (the same floating-point operations in the same order): the rms, the Welch PSD
//!   and its peak (a ring of one segment), the maxima, the Y/Q sliding mean (a ring of one
//!   window per wheel), the FSD activity;
//! * **from a decimated window**: the Sperling index and the band-limited frame acceleration
//!   maxima, computed per window of `sperling_window_s` (the whole measured record when it is 0
//!   or longer than the record; module docs of [`super`]). Each window is decimated by `q` to
//!   `fs' = fs / q ≥ 6.25 fp`, where `fp = max(40 Hz, band_high_hz)` is the highest frequency
//!   either metric uses (Sperling sums lines up to 40 Hz). The anti-alias filter is a
//!   linear-phase Kaiser-window FIR (cut-off fs'/2, stop band ≥ 90 dB from `fs' − fp`, so
//!   nothing aliases below fp; pass-band ripple ≈ 3e-5), applied to each window alone taken as
//!   periodic, as the batch definition's FFTs take it (the decimator restarts at each window
//!   and wraps at its ends). The band-passed frame signal is band limited, so its maximum
//!   between the decimated samples is found by evaluating its trigonometric interpolant at the
//!   full-rate instants around the largest decimated peaks. The factor `q` is the largest from
//!   `q_max / 2` to `q_max = ⌊fs / 6.25 fp⌋` that divides the window's length (the measured
//!   record's when it is the only window) — and, when the stream knows the record's length
//!   ([`MetricsStream::with_length`]; the run and `report` both do) and one does, also the
//!   trailing part's — so that each decimated window spans exactly its window's period and its
//!   FFT lines are the batch ones. (A trailing part no such factor divides is decimated to a
//!   period up to `q − 1` samples longer: its frame maxima then agree to ~2e-3, as a record of
//!   unknown length, tested.) When `fs < 12.5 fp` (steps of 8 ms and longer with the defaults)
//!   nothing is decimated and these metrics are exact too.
//!
//! Memory: one Welch segment, eight Y/Q windows, the running maxima, and the decimated current
//! window of three signals, `3 × 8 B × fs' × W` (173 kB for the shipped 14.4 s windows at
//! 500 Hz), plus one window's transforms at each window's end, dropped before the next sample —
//! the same at any run length (`windowed_stream_memory_is_one_window_at_any_length`). With
//! `sperling_window_s = 0` the window is the whole record: `3 × 8 B × fs'` per simulated second
//! and the whole-record transforms at the end (`docs/reliability.md`). The agreement
//! with the batch definition is tested on a broadband record, with and without windows
//! (`stream_matches_the_batch_definition`, `windowed_stream_matches_the_windowed_batch_definition`).

use super::{
    Direction, Metrics, MetricsError, MetricsOptions, fsd_open, sperling_window, yq_wheel,
};
use crate::VehicleSignals;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use schemas::validate::{self, Validate};
use schemas::wire::DamperSignals;
use std::f64::consts::PI;

/// Anti-alias stop-band attenuation of the decimation filter, dB.
const STOP_BAND_DB: f64 = 90.0;
/// Lowest ratio of the decimated sample rate to the highest frequency a metric uses.
const MIN_RATE_RATIO: f64 = 6.25;
/// Highest frequency of the Sperling sum, Hz (GB 5599).
const SPERLING_MAX_HZ: f64 = 40.0;
/// Decimated peaks whose full-rate neighbourhood is searched for the band-limited maximum.
const PEAK_CANDIDATES: usize = 32;

/// A linear-phase FIR low-pass evaluated at every `q`-th input of a record that is treated as
/// periodic (as the batch metrics' FFTs treat it): the outputs whose taps reach past either end
/// of the record wrap around and are computed when it ends, from its first and last taps' worth
/// of samples.
#[derive(Debug, Clone)]
struct Decimator<const C: usize> {
    q: usize,
    taps: Vec<f64>,
    /// The first `taps.len()` inputs.
    head: Vec<[f64; C]>,
    /// The last `taps.len()` inputs (input i at i mod len).
    ring: Vec<[f64; C]>,
    pushed: usize,
    /// Per signal, the outputs in order: first [`Self::wrapped_start`] places for the centres
    /// whose taps wrap at the record's start (filled by [`Self::finish`]), then those centred on
    /// inputs h, …, n − 1 − h (not wrapping). One `Vec<f64>` per signal, so that the end of the
    /// run can process (and drop) one signal at a time.
    mid: [Vec<f64>; C],
}

/// Modified Bessel function of the first kind, order 0 (power series; converges for any x).
fn bessel_i0(x: f64) -> f64 {
    let (mut sum, mut term, q) = (1.0, 1.0, x * x / 4.0);
    for k in 1..200 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

/// Kaiser-window low-pass taps (odd length, unity DC gain) for cut-off `fc` and transition
/// width `df`, both as fractions of the sample rate.
fn kaiser_low_pass(fc: f64, df: f64) -> Vec<f64> {
    let a = STOP_BAND_DB;
    let beta = 0.1102 * (a - 8.7);
    let mut len = ((a - 8.0) / (2.285 * 2.0 * PI * df)).ceil() as usize + 1;
    if len.is_multiple_of(2) {
        len += 1;
    }
    let h = (len - 1) / 2;
    let i0b = bessel_i0(beta);
    let mut taps: Vec<f64> = (0..len)
        .map(|j| {
            let x = j as f64 - h as f64;
            let sinc = if x == 0.0 {
                2.0 * fc
            } else {
                (2.0 * PI * fc * x).sin() / (PI * x)
            };
            let r = x / h.max(1) as f64;
            sinc * bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / i0b
        })
        .collect();
    let s: f64 = taps.iter().sum();
    taps.iter_mut().for_each(|t| *t /= s);
    taps
}

impl<const C: usize> Decimator<C> {
    /// `q` = 1: every input is an output (no filter).
    fn new(q: usize, dt_s: f64, pass_hz: f64) -> Self {
        let taps = if q > 1 {
            let fs = 1.0 / dt_s;
            let fs_out = fs / q as f64;
            kaiser_low_pass(0.5 * fs_out / fs, (fs_out - 2.0 * pass_hz) / fs)
        } else {
            vec![1.0]
        };
        let h = (taps.len() - 1) / 2;
        let start = h.div_ceil(q);
        Self {
            q,
            ring: vec![[0.0; C]; taps.len()],
            head: Vec::with_capacity(taps.len()),
            taps,
            pushed: 0,
            mid: std::array::from_fn(|_| vec![0.0; start]),
        }
    }

    /// The number of outputs at the record's start whose taps wrap (centres 0, q, … below h),
    /// for a record long enough to have them all.
    fn wrapped_start(&self) -> usize {
        self.half().div_ceil(self.q)
    }

    fn half(&self) -> usize {
        (self.taps.len() - 1) / 2
    }

    /// The output centred on input `c` from the inputs `at(c − h)`, …, `at(c + h)`.
    fn output(&self, c: usize, at: impl Fn(i64) -> [f64; C]) -> [f64; C] {
        let h = self.half() as i64;
        let mut y = [0.0; C];
        for (j, t) in self.taps.iter().enumerate() {
            let v = at(c as i64 - h + j as i64);
            for k in 0..C {
                y[k] += t * v[k];
            }
        }
        y
    }

    /// Reserves each signal's whole decimated record, `inputs` inputs long, at once: the record
    /// then never moves. Grown by doubling, each reallocation copied it into a new block, and
    /// the freed ones stayed resident in the allocator's heap (in the 600 s run the
    /// orchestrator's RSS rose in steps of 1–3 MB). Only address space is reserved
    /// (pages count once written); a reservation that fails leaves the growth by doubling.
    fn reserve_for(&mut self, inputs: usize) {
        let outputs = inputs.div_ceil(self.q);
        for m in &mut self.mid {
            let _ = m.try_reserve_exact(outputs.saturating_sub(m.len()));
        }
    }

    fn push(&mut self, x: [f64; C]) {
        let l = self.taps.len();
        let i = self.pushed;
        self.ring[i % l] = x;
        if self.head.len() < l {
            self.head.push(x);
        }
        self.pushed += 1;
        let h = self.half();
        if i >= 2 * h && (i - h).is_multiple_of(self.q) {
            let y = self.output(i - h, |j| self.ring[j as usize % l]);
            for (m, v) in self.mid.iter_mut().zip(y) {
                m.push(v);
            }
        }
    }

    /// Ends the record (a window) here: completes each signal's decimated record (every `q`-th
    /// input from the first, [`Self::record`]) with the outputs whose taps wrap, in place (no
    /// copy; the vectors keep their capacity for the next record, [`Self::restart`]).
    fn finish_record(&mut self) {
        let (n, l, h, q) = (self.pushed, self.taps.len(), self.half(), self.q);
        if n == 0 {
            self.mid.iter_mut().for_each(Vec::clear);
            return;
        }
        let at = |j: i64| -> [f64; C] {
            let j = j.rem_euclid(n as i64) as usize;
            if j < self.head.len() {
                self.head[j]
            } else {
                self.ring[j % l]
            }
        };
        // The centres whose taps wrap: before the first and after the last of `mid`'s (those
        // with h ≤ c < n − h), computed here into the places reserved at the start and appended
        // at the end; `mid` is the result (no copy of it).
        let start: Vec<[f64; C]> = (0..n)
            .step_by(q)
            .take_while(|&c| c < h)
            .map(|c| self.output(c, at))
            .collect();
        let end: Vec<[f64; C]> = (0..n)
            .step_by(q)
            .filter(|&c| c >= h && c + h >= n)
            .map(|c| self.output(c, at))
            .collect();
        let reserved = self.wrapped_start();
        for (k, o) in self.mid.iter_mut().enumerate() {
            // A record shorter than h has fewer wrapped centres at its start than reserved.
            o.drain(..reserved - start.len());
            for (slot, v) in o.iter_mut().zip(&start) {
                *slot = v[k];
            }
            o.extend(end.iter().map(|v| v[k]));
            debug_assert_eq!(o.len(), n.div_ceil(q));
        }
    }

    /// The decimated record of each signal, complete after [`Self::finish_record`].
    fn record(&self) -> &[Vec<f64>; C] {
        &self.mid
    }

    /// Starts a new record (the next window) with the allocations of the last one: nothing is
    /// allocated, so the memory of a stream of windows is that of one window.
    fn restart(&mut self) {
        let start = self.wrapped_start();
        self.head.clear();
        self.pushed = 0;
        for m in &mut self.mid {
            m.clear();
            m.resize(start, 0.0);
        }
    }

    /// The decimated record of each signal, the record ending here.
    #[cfg(test)]
    fn finish(mut self) -> [Vec<f64>; C] {
        self.finish_record();
        self.mid
    }
}

/// Welch PSD over a stream: a ring of one segment, a segment processed every half segment.
struct WelchStream {
    ns: usize,
    hop: usize,
    window: Vec<f64>,
    w2: f64,
    ring: Vec<f64>,
    n: usize,
    psd: Vec<f64>,
    count: usize,
    plan: std::sync::Arc<dyn rustfft::Fft<f64>>,
    /// The segment being transformed (reused: one allocation per run, not per segment).
    buf: Vec<Complex<f64>>,
}

impl std::fmt::Debug for WelchStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WelchStream")
            .field("ns", &self.ns)
            .field("n", &self.n)
            .field("count", &self.count)
            .finish_non_exhaustive()
    }
}

impl WelchStream {
    fn new(dt_s: f64, segment_s: f64) -> Self {
        let ns = (segment_s / dt_s).round() as usize;
        let window: Vec<f64> = (0..ns)
            .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / ns as f64).cos())
            .collect();
        let w2 = window.iter().map(|v| v * v).sum();
        let plan = FftPlanner::new().plan_fft_forward(ns.max(1));
        Self {
            ns,
            hop: (ns / 2).max(1),
            window,
            w2,
            ring: vec![0.0; ns.max(1)],
            n: 0,
            psd: vec![0.0; ns / 2 + 1],
            count: 0,
            plan,
            buf: Vec::with_capacity(ns),
        }
    }

    fn push(&mut self, x: f64, fs: f64) {
        let ns = self.ns;
        if ns < 8 {
            self.n += 1;
            return;
        }
        self.ring[self.n % ns] = x;
        self.n += 1;
        if self.n < ns || !(self.n - ns).is_multiple_of(self.hop) {
            return;
        }
        let start = self.n - ns;
        let seg = (0..ns).map(|j| self.ring[(start + j) % ns]);
        let mean = seg.clone().sum::<f64>() / ns as f64;
        self.buf.clear();
        self.buf.extend(
            seg.zip(&self.window)
                .map(|(v, wi)| Complex::new((v - mean) * wi, 0.0)),
        );
        let buf = &mut self.buf;
        self.plan.process(buf);
        for (k, p) in self.psd.iter_mut().enumerate() {
            let scale = if k == 0 || 2 * k == ns { 1.0 } else { 2.0 };
            *p += scale * buf[k].norm_sqr() / (fs * self.w2);
        }
        self.count += 1;
    }

    /// (peak density, its frequency, line spacing), f > 0, as the batch metrics take them.
    fn peak(&self, fs: f64) -> Result<(f64, f64, f64), MetricsError> {
        if self.ns < 8 || self.n < self.ns {
            return Err(MetricsError::TooShort {
                what: "Welch segment",
                samples: self.n,
                needed: self.ns.max(8),
            });
        }
        let (mut peak, mut peak_hz) = (0.0, 0.0);
        for (k, p) in self.psd.iter().enumerate().skip(1) {
            let p = p / self.count as f64;
            if p > peak {
                peak = p;
                peak_hz = k as f64 * fs / self.ns as f64;
            }
        }
        let df = if self.psd.len() > 1 {
            fs / self.ns as f64
        } else {
            0.0
        };
        Ok((peak, peak_hz, df))
    }
}

/// One wheel's Y/Q sliding mean over a stream (the ring grows up to the window length).
#[derive(Debug, Clone, Default)]
struct YqStream {
    ring: Vec<f64>,
    sum: f64,
    n: usize,
    best: f64,
}

impl YqStream {
    fn push(&mut self, r: f64, w: usize) {
        if self.n < w {
            self.ring.push(r);
            self.sum += r;
            self.n += 1;
            if self.n == w {
                self.best = self.sum / w as f64;
            }
            return;
        }
        let slot = self.n % w;
        self.sum += r - self.ring[slot];
        self.ring[slot] = r;
        self.n += 1;
        self.best = self.best.max(self.sum / w as f64);
    }

    /// The largest window mean; a record shorter than the window is one window.
    fn max(&self, w: usize) -> f64 {
        if self.n == 0 {
            f64::NEG_INFINITY
        } else if self.n < w {
            self.sum / self.n as f64
        } else {
            self.best
        }
    }
}

/// The run metrics, one sample at a time (module docs).
#[derive(Debug)]
pub struct MetricsStream {
    opts: MetricsOptions,
    dt_s: f64,
    skip: usize,
    /// Samples pushed, skipped ones included.
    seen: usize,
    /// Measured samples (after the skip).
    n: usize,
    sumsq: f64,
    h_max: [f64; 4],
    f_max: [f64; 4],
    travel: [f64; 4],
    open: [usize; 4],
    yq_w: usize,
    yq: [YqStream; 8],
    welch: WelchStream,
    /// The frames' lateral acceleration PSDs (frames 1 and 2).
    frame_welch: [WelchStream; 2],
    /// Samples per metrics window (`sperling_window_s / dt_s`); `None`: one window, the whole
    /// measured record (`sperling_window_s = 0`).
    window: Option<usize>,
    /// Full windows ended so far.
    windows: usize,
    /// Largest Sperling index of the full windows ended so far.
    ride_max: f64,
    /// Largest band-limited frame accelerations of the windows ended so far.
    frame_max: [f64; 2],
    /// Carbody lateral acceleration and the two frame lateral accelerations of the current
    /// window, decimated (the whole measured record when `window` is `None`).
    record: Decimator<3>,
}

/// Decimation factor of the whole-record metrics for a step and a highest used frequency.
fn decimation(dt_s: f64, pass_hz: f64) -> usize {
    let q = (1.0 / (dt_s * MIN_RATE_RATIO * pass_hz)).floor();
    if q >= 2.0 { q as usize } else { 1 }
}

/// The decimation factor for a measured record of `measured` samples: the largest factor from
/// `q_max / 2` to `q_max` that divides it, so that the decimated record spans exactly the
/// record's period (the line grid of its FFT is then the batch one); `q_max` itself when none
/// does or the length is not known.
fn aligned_decimation(q_max: usize, measured: Option<usize>) -> usize {
    match measured {
        Some(n) if n > 0 && q_max > 1 => (q_max.div_ceil(2).max(2)..=q_max)
            .rev()
            .find(|q| n.is_multiple_of(*q))
            .unwrap_or(q_max),
        _ => q_max,
    }
}

impl MetricsStream {
    /// A stream for samples `dt_s` apart; the options are validated here. Without the record's
    /// length the decimated record may be up to `q − 1` samples longer than the record, which
    /// shifts the whole-record metrics by up to ~2e-3 relative (module docs); prefer
    /// [`Self::with_length`] when the length is known.
    pub fn new(opts: &MetricsOptions, dt_s: f64) -> Result<Self, MetricsError> {
        Self::with_length(opts, dt_s, None)
    }

    /// A stream for `total_samples` samples (the skipped ones included) `dt_s` apart: the
    /// decimation factor is chosen to divide the measured record (see [`Self::decimation`]).
    /// Pushing another number of samples is allowed; the factor is then only not aligned.
    pub fn with_length(
        opts: &MetricsOptions,
        dt_s: f64,
        total_samples: Option<usize>,
    ) -> Result<Self, MetricsError> {
        opts.validate("metrics")?;
        validate::positive("metrics", "dt_s", dt_s)?;
        let pass_hz = SPERLING_MAX_HZ.max(opts.band_high_hz);
        let skip = (opts.skip_initial_s / dt_s).round() as usize;
        let measured = total_samples.map(|t| t.saturating_sub(skip));
        let window = (opts.sperling_window_s != 0.0)
            .then(|| (opts.sperling_window_s / dt_s).round() as usize);
        // What the decimated windows must span exactly: one window, or the whole record when it
        // is shorter than one window (or there are no windows).
        let span = match (window, measured) {
            (Some(w), Some(m)) => Some(w.min(m)),
            (Some(w), None) => Some(w),
            (None, m) => m,
        };
        let q_max = decimation(dt_s, pass_hz);
        // A trailing part shorter than a window is a window of the frame maxima too: a factor
        // dividing both its length and the window's, when one does, spans it exactly as well.
        let tail = match (window, measured) {
            (Some(w), Some(m)) if m > w && !m.is_multiple_of(w) => Some(m % w),
            _ => None,
        };
        let q = match (span, tail) {
            (Some(w), Some(t)) if q_max > 1 => (q_max.div_ceil(2).max(2)..=q_max)
                .rev()
                .find(|q| w.is_multiple_of(*q) && t.is_multiple_of(*q))
                .unwrap_or_else(|| aligned_decimation(q_max, span)),
            _ => aligned_decimation(q_max, span),
        };
        let mut record = Decimator::new(q, dt_s, pass_hz);
        if let Some(s) = span {
            record.reserve_for(s);
        }
        Ok(Self {
            opts: *opts,
            dt_s,
            skip,
            seen: 0,
            n: 0,
            sumsq: 0.0,
            h_max: [0.0; 4],
            f_max: [0.0; 4],
            travel: [0.0; 4],
            open: [0; 4],
            yq_w: 1,
            yq: Default::default(),
            welch: WelchStream::new(dt_s, opts.welch_segment_s),
            frame_welch: std::array::from_fn(|_| WelchStream::new(dt_s, opts.welch_segment_s)),
            window,
            windows: 0,
            ride_max: 0.0,
            frame_max: [0.0; 2],
            record,
        })
    }

    /// The decimation factor of the whole-record metrics (1: none).
    pub fn decimation(&self) -> usize {
        self.record.q
    }

    /// One sample: the vehicle signals and the damper outputs per position (all zero where no
    /// damper is) at the same instant.
    pub fn push(&mut self, s: &VehicleSignals, d: &[DamperSignals; 4]) {
        self.seen += 1;
        if self.seen <= self.skip {
            return;
        }
        if self.n == 0 {
            let speed = s.speed_m_per_s;
            let w = self.opts.yq_window_m;
            self.yq_w = if speed > 0.0 && w > 0.0 {
                ((w / (speed * self.dt_s)).round() as usize).max(1)
            } else {
                1
            };
        }
        self.n += 1;
        let p = (self.opts.carbody_point_bogie - 1) as usize;
        let acc = s.carbody_lateral_accel_m_per_s2[p];
        self.sumsq += acc * acc;
        self.welch.push(acc, 1.0 / self.dt_s);
        for (j, w) in self.frame_welch.iter_mut().enumerate() {
            w.push(s.frame_lateral_accel_m_per_s2[j], 1.0 / self.dt_s);
        }
        self.record.push([
            acc,
            s.frame_lateral_accel_m_per_s2[0],
            s.frame_lateral_accel_m_per_s2[1],
        ]);
        if self.window == Some(self.record.pushed) {
            self.end_window(true);
        }
        for (k, dk) in d.iter().enumerate() {
            self.h_max[k] = self.h_max[k].max(s.wheelset_lateral_force_n[k].abs());
            self.f_max[k] = self.f_max[k].max(dk.force_n.abs());
            self.travel[k] = self.travel[k]
                .max(dk.aux_travel_rebound_m.abs())
                .max(dk.aux_travel_compression_m.abs());
            self.open[k] += fsd_open(dk, self.opts.fsd_bypass_open_flow_m3_per_s) as usize;
            for side in 0..2 {
                self.yq[2 * k + side].push(yq_wheel(s, k, side), self.yq_w);
            }
        }
    }

    /// Ends the current window: its Sperling index (a full window, or the only one) and its
    /// band-limited frame maxima into the running maxima, then the decimator restarts with the
    /// same buffers. One window's transforms are alive at a time, dropped before returning.
    fn end_window(&mut self, sperling: bool) {
        let (q, dt) = (self.record.q, self.dt_s);
        let n = self.record.pushed;
        self.record.finish_record();
        let [acc, frame1, frame2] = self.record.record();
        if sperling {
            self.ride_max = super::max_or_nan(
                self.ride_max,
                sperling_window(acc, dt * q as f64, Direction::Lateral),
            );
        }
        let (lo, hi) = (self.opts.band_low_hz, self.opts.band_high_hz);
        for (best, x) in self.frame_max.iter_mut().zip([frame1, frame2]) {
            *best = super::max_or_nan(*best, band_limited_max(x, dt * q as f64, q, n, lo, hi));
        }
        if sperling && self.window == Some(n) {
            self.windows += 1;
        }
        self.record.restart();
    }

    /// The metrics of the measured record (errors as the batch definition's: a record too short
    /// for the Sperling index or a Welch segment).
    pub fn finish(mut self) -> Result<Metrics, MetricsError> {
        let (n, dt) = (self.n, self.dt_s);
        if self.window.is_some_and(|w| w < 2) || n < 2 {
            return Err(MetricsError::TooShort {
                what: "Sperling window",
                samples: n,
                needed: 2,
            });
        }
        let (peak, peak_hz, df) = self.welch.peak(1.0 / dt)?;
        let mut frame_psd = [(0.0, 0.0); 2];
        for (fp, w) in frame_psd.iter_mut().zip(&self.frame_welch) {
            let (p, hz, _) = w.peak(1.0 / dt)?;
            *fp = (p, hz);
        }
        // The part after the last full window: the only window when there was none (a record
        // shorter than one window, or no windows), else a trailing part shorter than a window,
        // which the Sperling index leaves out and the frame maxima evaluate as its own window.
        if self.record.pushed > 0 {
            let only = self.windows == 0;
            self.end_window(only);
        }
        let w = self.yq_w;
        let yq: [f64; 4] = std::array::from_fn(|k| {
            let v = self.yq[2 * k].max(w).max(self.yq[2 * k + 1].max(w));
            if v.is_finite() { v } else { 0.0 }
        });
        Ok(Metrics {
            ride_index_lateral: self.ride_max,
            ride_index_window_s: super::ride_index_window_s(self.opts.sperling_window_s, dt, n),
            carbody_lateral_accel_rms_mps2: if n == 0 {
                0.0
            } else {
                (self.sumsq / n as f64).sqrt()
            },
            carbody_lateral_accel_psd_peak: peak,
            carbody_lateral_accel_psd_peak_hz: peak_hz,
            psd_resolution_hz: df,
            frame_lateral_accel_psd_peak: frame_psd.map(|p| p.0),
            frame_lateral_accel_psd_peak_hz: frame_psd.map(|p| p.1),
            frame_lateral_accel_max_mps2: self.frame_max,
            wheelset_lateral_force_max_n: self.h_max,
            yq_max: yq,
            yaw_damper_force_max_n: self.f_max,
            fsd_aux_travel_max_m: self.travel,
            fsd_bypass_open_fraction: self
                .open
                .map(|o| if n == 0 { 0.0 } else { o as f64 / n as f64 }),
        })
    }
}

/// Largest absolute value of the brick-wall band-pass of a record of `n` full-rate samples
/// given decimated by `q` (`x`, interval `dt_s`): the decimated band-passed samples, refined at
/// the full-rate instants around the largest decimated peaks by the trigonometric interpolant of
/// the kept lines. `q` = 1: the batch [`super::band_pass_max`], bit for bit.
///
/// One forward transform serves both the band-pass and the interpolant (the kept lines are
/// copied before the inverse transform, done in place); `x` is consumed (dropped once
/// transformed), so one signal's buffer is alive at a time.
///
/// The forward and the inverse plan are never alive together: each comes from its own planner
/// and is dropped once used (one planner for both keeps the forward plan cached while the
/// inverse one is built). For a record length with a large prime factor rustfft plans
/// Bluestein's algorithm, whose plan holds an inner transform of ≥ 2m − 1 points and its
/// multiplier: ≈ 25 MB at m = 298 307 (the default scenario's 600 s record), so two plans at
/// once were ≈ 50 MB (`docs/reliability.md`). The plans are built deterministically
/// from the length and direction alone, so a fresh planner gives the same plan and the same
/// result bit for bit.
fn band_limited_max(x: &[f64], dt_s: f64, q: usize, n: usize, low_hz: f64, high_hz: f64) -> f64 {
    let m = x.len();
    if m == 0 {
        return 0.0;
    }
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    let forward = FftPlanner::new().plan_fft_forward(m);
    forward.process(&mut buf);
    drop(forward);
    // The band-pass of `super::band_pass`: every line outside [low, high] zeroed.
    let df = 1.0 / (m as f64 * dt_s);
    for (k, b) in buf.iter_mut().enumerate() {
        let f = k.min(m - k) as f64 * df;
        if f < low_hz || f > high_hz {
            *b = Complex::new(0.0, 0.0);
        }
    }
    // The interpolant's lines: the kept positive-frequency lines below Nyquist.
    let lines: Vec<(f64, Complex<f64>)> = if q == 1 || m < 3 {
        Vec::new()
    } else {
        (1..m.div_ceil(2))
            .filter(|&k| (low_hz..=high_hz).contains(&(k as f64 * df)))
            .map(|k| (k as f64, buf[k]))
            .collect()
    };
    let inverse = FftPlanner::new().plan_fft_inverse(m);
    inverse.process(&mut buf);
    drop(inverse);
    let y: Vec<f64> = buf.iter().map(|c| c.re / m as f64).collect();
    drop(buf);
    let sampled = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if q == 1 || m < 3 || sampled == 0.0 {
        return sampled;
    }
    // Candidates: local maxima of |y| within the bound of what sampling can miss.
    let bound = sampled * (PI * high_hz * dt_s).cos().powi(2);
    let mut cand: Vec<usize> = (0..m)
        .filter(|&i| {
            y[i].abs() >= bound
                && (i == 0 || y[i].abs() >= y[i - 1].abs())
                && (i + 1 == m || y[i].abs() >= y[i + 1].abs())
        })
        .collect();
    cand.sort_by(|a, b| y[*b].abs().total_cmp(&y[*a].abs()));
    cand.truncate(PEAK_CANDIDATES);
    let eval = |tau: f64| -> f64 {
        2.0 * lines
            .iter()
            .map(|(k, c)| (c * Complex::from_polar(1.0, 2.0 * PI * k * tau / m as f64)).re)
            .sum::<f64>()
            / m as f64
    };
    let mut best = sampled;
    for c in cand {
        for j in 1..q {
            for full in [(c * q + j) as i64, (c * q) as i64 - j as i64] {
                if full >= 0 && (full as usize) < n {
                    best = best.max(eval(full as f64 / q as f64).abs());
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::super::compute_with_dampers;
    use super::*;
    use approx::assert_relative_eq;

    /// Prints the relative differences of the two whole-record metrics of `a` against `b`.
    fn print_whole_record_differences(label: &str, a: &Metrics, b: &Metrics) {
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
        let (fa, fb) = (
            a.frame_lateral_accel_max_mps2,
            b.frame_lateral_accel_max_mps2,
        );
        eprintln!(
            "{label}: Sperling {:.2e}, frame 1 {:.2e}, frame 2 {:.2e} (relative)",
            rel(a.ride_index_lateral, b.ride_index_lateral),
            rel(fa[0], fb[0]),
            rel(fa[1], fb[1])
        );
    }

    fn run_stream(
        sig: &[VehicleSignals],
        d: &[[DamperSignals; 4]],
        dt: f64,
        opts: &MetricsOptions,
    ) -> Metrics {
        let mut s = MetricsStream::new(opts, dt).unwrap();
        for (v, x) in sig.iter().zip(d) {
            s.push(v, x);
        }
        s.finish().unwrap()
    }

    /// The stream told the record's length ([`MetricsStream::with_length`]): its decimation
    /// factor and its metrics.
    fn run_stream_of_known_length(
        sig: &[VehicleSignals],
        d: &[[DamperSignals; 4]],
        dt: f64,
        opts: &MetricsOptions,
    ) -> (usize, Metrics) {
        let mut s = MetricsStream::with_length(opts, dt, Some(sig.len())).unwrap();
        for (v, x) in sig.iter().zip(d) {
            s.push(v, x);
        }
        (s.decimation(), s.finish().unwrap())
    }

    /// A broadband record like a locomotive run's: carbody acceleration with a 1.8 Hz hunting
    /// line, a 12 Hz and a 33 Hz line and white noise (all of 0–fs/2); frame accelerations with
    /// 4 Hz, 9 Hz and 60 Hz lines and noise; wheel forces, speed and damper outputs varying.
    fn broadband(dt: f64, n: usize, seed: u64) -> (Vec<VehicleSignals>, Vec<[DamperSignals; 4]>) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut sig = vec![VehicleSignals::default(); n];
        let mut d = vec![[DamperSignals::default(); 4]; n];
        for i in 0..n {
            let t = i as f64 * dt;
            let s = &mut sig[i];
            s.speed_m_per_s = 55.6;
            s.carbody_lateral_accel_m_per_s2 = [
                0.3 * (2.0 * PI * 1.8 * t).sin()
                    + 0.05 * (2.0 * PI * 12.0 * t).sin()
                    + 0.02 * (2.0 * PI * 33.0 * t + 0.3).sin()
                    + 0.05 * rng.random_range(-1.0..1.0),
                0.1 * (2.0 * PI * 2.2 * t).sin(),
            ];
            s.frame_lateral_accel_m_per_s2 = [
                0.8 * (2.0 * PI * 4.0 * t).sin()
                    + 0.5 * (2.0 * PI * 9.0 * t + 1.0).sin()
                    + 1.5 * (2.0 * PI * 60.0 * t).sin()
                    + 0.3 * rng.random_range(-1.0..1.0),
                0.6 * (2.0 * PI * 7.3 * t).sin() + 0.2 * rng.random_range(-1.0..1.0),
            ];
            s.wheel_vertical_force_n = [100e3 + 5e3 * rng.random_range(-1.0..1.0); 8];
            for w in 0..8 {
                s.wheel_lateral_force_n[w] = 20e3 * (2.0 * PI * 1.8 * t + w as f64).sin()
                    + 2e3 * rng.random_range(-1.0..1.0);
            }
            s.wheelset_lateral_force_n = [15e3 * (2.0 * PI * 1.8 * t).cos(); 4];
            for (k, dk) in d[i].iter_mut().enumerate() {
                *dk = DamperSignals {
                    force_n: 8e3 * (2.0 * PI * 1.8 * t + k as f64).sin(),
                    aux_travel_rebound_m: 1e-3 * (2.0 * PI * 1.8 * t).sin().abs(),
                    fsd_flow_rebound_m3_per_s: if (2.0 * PI * 1.8 * t).sin() > 0.9 {
                        1e-6
                    } else {
                        0.0
                    },
                    ..DamperSignals::default()
                };
            }
        }
        (sig, d)
    }

    /// Against the batch definition (`compute_with_dampers`) on the same 14.4 s broadband record
    /// at the shipped 0.1 ms step (decimation 40): every metric but the whole-record Sperling
    /// index and the frame maxima bit for bit; those two within 1e-4 relative (the FIR's
    /// pass-band ripple is ≈ 3e-5; the record's edges see zeros outside it in both).
    #[test]
    fn stream_matches_the_batch_definition() {
        let dt = 1e-4;
        let n = 164_000;
        let (sig, d) = broadband(dt, n, 11);
        let opts = MetricsOptions::default();
        let batch = compute_with_dampers(&sig, &d, dt, &opts).unwrap();
        let mut s = MetricsStream::new(&opts, dt).unwrap();
        assert_eq!(s.decimation(), 40);
        for (v, x) in sig.iter().zip(&d) {
            s.push(v, x);
        }
        let m = s.finish().unwrap();
        print_whole_record_differences("stream vs batch", &m, &batch);
        assert_relative_eq!(
            m.ride_index_lateral,
            batch.ride_index_lateral,
            max_relative = 1e-4
        );
        for j in 0..2 {
            assert_relative_eq!(
                m.frame_lateral_accel_max_mps2[j],
                batch.frame_lateral_accel_max_mps2[j],
                max_relative = 1e-4
            );
        }
        let exact = |x: &Metrics| {
            (
                x.ride_index_window_s,
                x.carbody_lateral_accel_rms_mps2,
                x.carbody_lateral_accel_psd_peak,
                x.carbody_lateral_accel_psd_peak_hz,
                x.psd_resolution_hz,
                x.frame_lateral_accel_psd_peak,
                x.frame_lateral_accel_psd_peak_hz,
            )
        };
        assert_eq!(exact(&m), exact(&batch));
        assert_eq!(
            (
                m.wheelset_lateral_force_max_n,
                m.yq_max,
                m.yaw_damper_force_max_n
            ),
            (
                batch.wheelset_lateral_force_max_n,
                batch.yq_max,
                batch.yaw_damper_force_max_n
            )
        );
        assert_eq!(
            (m.fsd_aux_travel_max_m, m.fsd_bypass_open_fraction),
            (batch.fsd_aux_travel_max_m, batch.fsd_bypass_open_fraction)
        );
        // Without the length (`new`), a measured record that is not a whole number of decimated
        // samples (144 017 samples, no factor from 20 to 40 divides it): the decimated record's
        // period is then 23 samples (2.3 ms) longer than the record's, which shifts its line
        // grid; measured 2.6e-4 (Sperling), 2.2e-3 and 9.0e-4 (frame maxima) relative, the size
        // of the batch definition's own change when the record ends 23 samples later (printed).
        // Bound asserted: 5e-3.
        let (sig2, d2) = broadband(dt, n + 17, 11);
        let b2 = compute_with_dampers(&sig2, &d2, dt, &opts).unwrap();
        let m2 = run_stream(&sig2, &d2, dt, &opts);
        // Knowing the length (`with_length`), the stream picks a factor dividing the measured
        // record (144 020 samples: 38) and agrees as the aligned record does.
        let (sig3, d3) = broadband(dt, n + 20, 11);
        let b3 = compute_with_dampers(&sig3, &d3, dt, &opts).unwrap();
        let mut s3 = MetricsStream::with_length(&opts, dt, Some(sig3.len())).unwrap();
        assert_eq!(s3.decimation(), 38);
        for (v, x) in sig3.iter().zip(&d3) {
            s3.push(v, x);
        }
        let m3 = s3.finish().unwrap();
        assert_relative_eq!(
            m3.ride_index_lateral,
            b3.ride_index_lateral,
            max_relative = 1e-4
        );
        for j in 0..2 {
            assert_relative_eq!(
                m3.frame_lateral_accel_max_mps2[j],
                b3.frame_lateral_accel_max_mps2[j],
                max_relative = 1e-4
            );
        }
        print_whole_record_differences("not aligned", &m2, &b2);
        let (sig_longer, d_longer) = broadband(dt, n + 40, 11);
        let b2_longer = compute_with_dampers(&sig_longer, &d_longer, dt, &opts).unwrap();
        print_whole_record_differences("batch, record 23 samples longer", &b2_longer, &b2);
        assert_relative_eq!(
            m2.ride_index_lateral,
            b2.ride_index_lateral,
            max_relative = 5e-3
        );
        for j in 0..2 {
            assert_relative_eq!(
                m2.frame_lateral_accel_max_mps2[j],
                b2.frame_lateral_accel_max_mps2[j],
                max_relative = 5e-3
            );
        }
    }

    /// Against the batch definition with windows (`sperling_window_s` = 5 s, the windowed
    /// Sperling index and frame maxima of the module docs) on the broadband record of
    /// [`stream_matches_the_batch_definition`] at the 0.1 ms step: 144 000 measured samples, two
    /// 5 s windows and a 4.4 s trailing part (which the frame maxima use as its own window). The
    /// windowed metrics within the same 1e-4 relative as the whole-record ones, the window
    /// length reported exactly and every other metric bit for bit. The same for a record 25
    /// samples longer (a tail of 44 025 samples: the factor 25 divides it and the window). Then
    /// a record 17 samples longer, whose tail no factor from 20 to 40 divides together with the
    /// window, so that it is not a whole number of decimated samples (its period rounded up by
    /// up to q − 1 samples, as a record of unknown length in
    /// [`stream_matches_the_batch_definition`]): the frame maxima within the 5e-3 of that case,
    /// the Sperling index (full windows only, all aligned) within 1e-4.
    #[test]
    fn windowed_stream_matches_the_windowed_batch_definition() {
        let dt = 1e-4;
        let n = 164_000;
        let opts = MetricsOptions {
            sperling_window_s: 5.0,
            ..MetricsOptions::default()
        };
        for (len, q, frame_tol) in [(n, 40, 1e-4), (n + 25, 25, 1e-4), (n + 17, 40, 5e-3)] {
            let (sig, d) = broadband(dt, len, 11);
            let batch = compute_with_dampers(&sig, &d, dt, &opts).unwrap();
            let (decimation, m) = run_stream_of_known_length(&sig, &d, dt, &opts);
            assert_eq!(
                decimation, q,
                "{len} samples: 50 000 per window, the factor dividing the window and (when one does) the tail"
            );
            print_whole_record_differences(
                &format!("windowed, {len} samples: stream vs batch"),
                &m,
                &batch,
            );
            assert_eq!(m.ride_index_window_s, 5.0);
            assert_eq!(batch.ride_index_window_s, 5.0);
            assert_relative_eq!(
                m.ride_index_lateral,
                batch.ride_index_lateral,
                max_relative = 1e-4
            );
            for j in 0..2 {
                assert_relative_eq!(
                    m.frame_lateral_accel_max_mps2[j],
                    batch.frame_lateral_accel_max_mps2[j],
                    max_relative = frame_tol
                );
            }
            let exact = |x: &Metrics| {
                (
                    x.carbody_lateral_accel_rms_mps2,
                    x.carbody_lateral_accel_psd_peak,
                    x.carbody_lateral_accel_psd_peak_hz,
                    x.psd_resolution_hz,
                    x.frame_lateral_accel_psd_peak,
                    x.frame_lateral_accel_psd_peak_hz,
                    x.wheelset_lateral_force_max_n,
                    x.yq_max,
                    x.yaw_damper_force_max_n,
                    x.fsd_aux_travel_max_m,
                    x.fsd_bypass_open_fraction,
                )
            };
            assert_eq!(exact(&m), exact(&batch));
            // The windows are used: over the whole record (a finer line grid, hence a different
            // sum over the noise's lines) the ride index differs.
            let whole = compute_with_dampers(&sig, &d, dt, &MetricsOptions::default()).unwrap();
            assert!(
                (whole.ride_index_lateral - batch.ride_index_lateral).abs()
                    > 1e-4 * batch.ride_index_lateral,
                "{} {}",
                whole.ride_index_lateral,
                batch.ride_index_lateral
            );
        }
    }

    /// Closed form of the windowed metrics (module docs): in 2 s windows at the 0.1 ms step
    /// (decimated by 40), a 2.5 Hz sine (5 whole periods per window: one spectral line, left as
    /// it is by the 0.5–10 Hz brick wall) of amplitude A = 0.5 m/s² in the first window and
    /// 0.3 A in the second gives the frame maximum A and the Sperling index of the first window,
    /// 3.57 (A³ · 0.8 f² / f)^0.1 = 3.57 · 0.25^0.1 (GB 5599 lateral weighting, f ≤ 5.4 Hz); the
    /// other frame, 0.3 A first and A second, gives A too (the maximum of the later window). The
    /// batch definition gives the same closed forms to 1e-9, the stream to 1e-4 (the decimation
    /// filter's pass-band ripple ≈ 3e-5). Over the whole record (no windows) the amplitude step
    /// spreads the line, and the ride index is lower than the first window's.
    #[test]
    fn windowed_maxima_are_those_of_the_largest_window() {
        let (dt, n, a, f) = (1e-4, 40_000, 0.5, 2.5);
        let sig: Vec<VehicleSignals> = (0..n)
            .map(|i| {
                let (first, x) = (i < n / 2, (2.0 * PI * f * i as f64 * dt).sin());
                let (k1, k2) = if first { (1.0, 0.3) } else { (0.3, 1.0) };
                VehicleSignals {
                    carbody_lateral_accel_m_per_s2: [k1 * a * x, 0.0],
                    frame_lateral_accel_m_per_s2: [k1 * a * x, k2 * a * x],
                    ..VehicleSignals::default()
                }
            })
            .collect();
        let d = vec![[DamperSignals::default(); 4]; n];
        let opts = MetricsOptions {
            sperling_window_s: 2.0,
            skip_initial_s: 0.0,
            welch_segment_s: 1.0,
            ..MetricsOptions::default()
        };
        let w = 3.57 * 0.25f64.powf(0.1);
        let batch = compute_with_dampers(&sig, &d, dt, &opts).unwrap();
        let (decimation, m) = run_stream_of_known_length(&sig, &d, dt, &opts);
        assert_eq!(decimation, 40);
        assert_relative_eq!(batch.ride_index_lateral, w, max_relative = 1e-9);
        assert_relative_eq!(m.ride_index_lateral, w, max_relative = 1e-4);
        for j in 0..2 {
            assert_relative_eq!(
                batch.frame_lateral_accel_max_mps2[j],
                a,
                max_relative = 1e-9
            );
            assert_relative_eq!(m.frame_lateral_accel_max_mps2[j], a, max_relative = 1e-4);
        }
        assert_eq!(
            (m.ride_index_window_s, batch.ride_index_window_s),
            (2.0, 2.0)
        );
        let whole = compute_with_dampers(
            &sig,
            &d,
            dt,
            &MetricsOptions {
                sperling_window_s: 0.0,
                ..opts
            },
        )
        .unwrap();
        assert!(
            whole.ride_index_lateral < w - 1e-3,
            "whole record {} against the first window's {w}",
            whole.ride_index_lateral
        );
    }

    /// The trailing part shorter than a window (module docs): left out of the Sperling index,
    /// evaluated as its own shorter window by the frame maxima. Closed form: 2 s windows over a
    /// 5 s record at the 0.1 ms step, a 5 Hz sine (whole periods in each window and in the 1 s
    /// tail) of amplitude 0.3 A in the two full windows and A = 0.8 m/s² in the tail: the frame
    /// maximum is A (the tail's), the Sperling index that of 0.3 A,
    /// 3.57 ((0.3 A)³ · 0.8 f² / f)^0.1 (f = 5 Hz ≤ 5.4 Hz), in the batch (1e-9) and the stream
    /// (1e-4; the tail of 10 000 samples is a whole number of decimated ones).
    #[test]
    fn the_trailing_part_counts_for_the_frame_maxima_not_for_the_sperling_index() {
        let (dt, n, a, f) = (1e-4, 50_000, 0.8, 5.0);
        let sig: Vec<VehicleSignals> = (0..n)
            .map(|i| {
                let x = if i < 40_000 { 0.3 * a } else { a } * (2.0 * PI * f * i as f64 * dt).sin();
                VehicleSignals {
                    carbody_lateral_accel_m_per_s2: [x, 0.0],
                    frame_lateral_accel_m_per_s2: [x, x],
                    ..VehicleSignals::default()
                }
            })
            .collect();
        let d = vec![[DamperSignals::default(); 4]; n];
        let opts = MetricsOptions {
            sperling_window_s: 2.0,
            skip_initial_s: 0.0,
            welch_segment_s: 1.0,
            ..MetricsOptions::default()
        };
        let w = 3.57 * ((0.3 * a).powi(3) * 0.8 * f).powf(0.1);
        let batch = compute_with_dampers(&sig, &d, dt, &opts).unwrap();
        let (_, m) = run_stream_of_known_length(&sig, &d, dt, &opts);
        assert_relative_eq!(batch.ride_index_lateral, w, max_relative = 1e-9);
        assert_relative_eq!(m.ride_index_lateral, w, max_relative = 1e-4);
        for j in 0..2 {
            assert_relative_eq!(
                batch.frame_lateral_accel_max_mps2[j],
                a,
                max_relative = 1e-9
            );
            assert_relative_eq!(m.frame_lateral_accel_max_mps2[j], a, max_relative = 1e-4);
        }
    }

    /// A non-finite sample is not hidden by the maximum over windows: one NaN carbody sample in
    /// the second of three 0.5 s windows gives a NaN ride index in the stream and in the batch
    /// definition, as over the whole record (where the NaN reaches the Sperling sum directly).
    #[test]
    fn a_nan_window_gives_a_nan_ride_index() {
        let dt = 1e-4;
        let (mut sig, d) = broadband(dt, 15_000, 3);
        sig[7_000].carbody_lateral_accel_m_per_s2[0] = f64::NAN;
        for window_s in [0.5, 0.0] {
            let opts = MetricsOptions {
                sperling_window_s: window_s,
                skip_initial_s: 0.0,
                welch_segment_s: 0.2,
                ..MetricsOptions::default()
            };
            assert!(
                run_stream(&sig, &d, dt, &opts).ride_index_lateral.is_nan(),
                "stream, window {window_s} s"
            );
            assert!(
                compute_with_dampers(&sig, &d, dt, &opts)
                    .unwrap()
                    .ride_index_lateral
                    .is_nan(),
                "batch, window {window_s} s"
            );
        }
    }

    /// A measured record shorter than one window is one window over the whole record: with
    /// `sperling_window_s` = 20 s, a 14.4 s measured record (the broadband one, 0.1 ms) gives
    /// exactly (bit for bit, the reported window length included: the record's, 14.4 s) the
    /// metrics of `sperling_window_s = 0`, in the stream (the same decimation factor, chosen to
    /// divide the record) and in the batch definition.
    #[test]
    fn a_record_shorter_than_the_window_is_one_window() {
        let dt = 1e-4;
        let (sig, d) = broadband(dt, 164_000, 11);
        let whole = MetricsOptions::default();
        let long = MetricsOptions {
            sperling_window_s: 20.0,
            ..whole
        };
        let stream = |o: &MetricsOptions| run_stream_of_known_length(&sig, &d, dt, o);
        let (qa, a) = stream(&long);
        let (qb, b) = stream(&whole);
        assert_eq!(qa, qb);
        assert_eq!(a, b);
        assert_relative_eq!(a.ride_index_window_s, 14.4, max_relative = 1e-12);
        assert_eq!(
            compute_with_dampers(&sig, &d, dt, &long).unwrap(),
            compute_with_dampers(&sig, &d, dt, &whole).unwrap()
        );
    }

    /// Without decimation (a 10 ms step: fs = 100 Hz < 12.5 · 40 Hz) the stream is the batch
    /// definition bit for bit, whole-record Sperling and frame maxima included.
    #[test]
    fn without_decimation_the_stream_is_the_batch_bit_for_bit() {
        let dt = 1e-2;
        let (sig, d) = broadband(dt, 2400, 3);
        let opts = MetricsOptions::default();
        assert_eq!(MetricsStream::new(&opts, dt).unwrap().decimation(), 1);
        assert_eq!(
            run_stream(&sig, &d, dt, &opts),
            compute_with_dampers(&sig, &d, dt, &opts).unwrap()
        );
    }

    /// The anti-alias filter (closed-form properties of the Kaiser design): unity gain at DC,
    /// pass band flat within 1e-4 up to 40 Hz, and a 300 Hz line (which would alias to 50 Hz at
    /// 250 Hz) attenuated by more than 85 dB, at the 0.1 ms step.
    #[test]
    fn the_decimation_filter_passes_the_band_and_stops_the_aliases() {
        let dt = 1e-4;
        let d = Decimator::<1>::new(40, dt, 40.0);
        let gain = |f: f64| -> f64 {
            let h = d.half() as f64;
            let c: Complex<f64> = d
                .taps
                .iter()
                .enumerate()
                .map(|(j, t)| t * Complex::from_polar(1.0, -2.0 * PI * f * (j as f64 - h) * dt))
                .sum();
            c.norm()
        };
        assert_relative_eq!(gain(0.0), 1.0, max_relative = 1e-12);
        for f in [0.5, 5.0, 20.0, 40.0] {
            assert!((gain(f) - 1.0).abs() < 1e-4, "gain at {f} Hz = {}", gain(f));
        }
        for f in [210.0, 300.0, 1000.0, 4999.0] {
            assert!(
                gain(f) < 10f64.powf(-85.0 / 20.0),
                "gain at {f} Hz = {}",
                gain(f)
            );
        }
    }

    /// The frame maximum between decimated samples: a 6.25 Hz sine of amplitude 1 (in band, a
    /// period of exactly 40 decimated samples) whose crests fall midway between the 4 ms
    /// decimated samples, so that those alone are 1 − cos(2π · 6.25 · 0.002) = 0.3 % low; the
    /// stream agrees with the batch band-pass maximum of the full-rate record to 1e-4, and that
    /// is 1 (60 whole periods: the brick wall leaves the sine as it is).
    #[test]
    fn the_band_limited_maximum_is_found_between_decimated_samples() {
        let dt = 1e-4;
        let n = 96_000; // 60 whole periods: no leakage at the record's wrap
        let sig: Vec<VehicleSignals> = (0..n)
            .map(|i| VehicleSignals {
                frame_lateral_accel_m_per_s2: [
                    (2.0 * PI * 6.25 * i as f64 * dt + PI / 2.0 - 2.0 * PI * 6.25 * 0.002).sin(),
                    0.0,
                ],
                ..VehicleSignals::default()
            })
            .collect();
        let d = vec![[DamperSignals::default(); 4]; n];
        let opts = MetricsOptions {
            skip_initial_s: 0.0,
            ..MetricsOptions::default()
        };
        let m = run_stream(&sig, &d, dt, &opts);
        let x: Vec<f64> = sig
            .iter()
            .map(|s| s.frame_lateral_accel_m_per_s2[0])
            .collect();
        let batch = super::super::band_pass_max(&x, dt, opts.band_low_hz, opts.band_high_hz);
        assert_relative_eq!(batch, 1.0, max_relative = 1e-9);
        assert_relative_eq!(
            m.frame_lateral_accel_max_mps2[0],
            batch,
            max_relative = 1e-4
        );
        let sampled: f64 = x.iter().step_by(40).fold(0.0, |a, v| a.max(v.abs()));
        assert!(
            sampled < 1.0 - 1e-3,
            "the decimated samples miss the crest: {sampled}"
        );
    }

    /// The band-limited maximum before the streamed computation's memory work: `super::band_pass`
    /// (one forward and one inverse transform) and a second forward transform of the same record
    /// for the interpolant. Kept as the reference of [`band_limited_max`].
    fn band_limited_max_two_ffts(
        x: &[f64],
        dt_s: f64,
        q: usize,
        n: usize,
        low_hz: f64,
        high_hz: f64,
    ) -> f64 {
        let y = super::super::band_pass(x, dt_s, low_hz, high_hz);
        let sampled = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let m = x.len();
        if q == 1 || m < 3 || sampled == 0.0 {
            return sampled;
        }
        let mut spec: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
        FftPlanner::new().plan_fft_forward(m).process(&mut spec);
        let df = 1.0 / (m as f64 * dt_s);
        let lines: Vec<(f64, Complex<f64>)> = (1..m.div_ceil(2))
            .filter(|&k| (low_hz..=high_hz).contains(&(k as f64 * df)))
            .map(|k| (k as f64, spec[k]))
            .collect();
        let bound = sampled * (PI * high_hz * dt_s).cos().powi(2);
        let mut cand: Vec<usize> = (0..m)
            .filter(|&i| {
                y[i].abs() >= bound
                    && (i == 0 || y[i].abs() >= y[i - 1].abs())
                    && (i + 1 == m || y[i].abs() >= y[i + 1].abs())
            })
            .collect();
        cand.sort_by(|a, b| y[*b].abs().total_cmp(&y[*a].abs()));
        cand.truncate(PEAK_CANDIDATES);
        let eval = |tau: f64| -> f64 {
            2.0 * lines
                .iter()
                .map(|(k, c)| (c * Complex::from_polar(1.0, 2.0 * PI * k * tau / m as f64)).re)
                .sum::<f64>()
                / m as f64
        };
        let mut best = sampled;
        for c in cand {
            for j in 1..q {
                for full in [(c * q + j) as i64, (c * q) as i64 - j as i64] {
                    if full >= 0 && (full as usize) < n {
                        best = best.max(eval(full as f64 / q as f64).abs());
                    }
                }
            }
        }
        best
    }

    /// One transform instead of two gives the same maximum bit for bit (the same forward
    /// transform of the same record, the same kept lines, the same inverse), against the
    /// two-transform implementation it replaced: the broadband frame signals decimated by 40
    /// and 38 (even and odd decimated lengths), undecimated (q = 1, the batch band-pass
    /// maximum), a band holding no line, and records of 0 to 3 samples.
    #[test]
    fn one_transform_gives_the_band_limited_maximum_of_two_bit_for_bit() {
        let dt = 1e-4;
        let (sig, _) = broadband(dt, 40_000, 7);
        let mut checked = 0;
        for q in [40usize, 38, 1] {
            for j in 0..2 {
                let x: Vec<f64> = sig
                    .iter()
                    .step_by(q)
                    .map(|s| s.frame_lateral_accel_m_per_s2[j])
                    .collect();
                for (lo, hi) in [(0.5, 10.0), (0.5, 40.0), (1000.0, 2000.0)] {
                    let (a, b) = (
                        band_limited_max(&x, dt * q as f64, q, sig.len(), lo, hi),
                        band_limited_max_two_ffts(&x, dt * q as f64, q, sig.len(), lo, hi),
                    );
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "q {q}, frame {j}, band {lo}-{hi} Hz: {a} against {b}"
                    );
                    checked += 1;
                }
            }
            assert_eq!(
                super::super::band_pass_max(
                    &sig.iter()
                        .map(|s| s.frame_lateral_accel_m_per_s2[0])
                        .collect::<Vec<_>>(),
                    dt,
                    0.5,
                    10.0
                )
                .to_bits(),
                band_limited_max(
                    &sig.iter()
                        .map(|s| s.frame_lateral_accel_m_per_s2[0])
                        .collect::<Vec<_>>(),
                    dt,
                    1,
                    sig.len(),
                    0.5,
                    10.0
                )
                .to_bits()
            );
        }
        for len in 0..4 {
            let x: Vec<f64> = (0..len).map(|i| (i as f64 * 0.7).sin()).collect();
            assert_eq!(
                band_limited_max(&x, 4e-3, 40, len * 40, 0.5, 10.0).to_bits(),
                band_limited_max_two_ffts(&x, 4e-3, 40, len * 40, 0.5, 10.0).to_bits(),
                "{len} samples"
            );
        }
        assert!(checked == 18);
    }

    /// At record lengths with large prime factors (the primes 1009 and 1019 = 2 · 509 + 1, and
    /// the default scenario's 120 s record of 58 307 = 199 · 293 decimated samples, which
    /// rustfft's planner transforms with Bluestein's algorithm: seen in an allocation trace of
    /// that run), where the forward and inverse plans are large and are now built by separate
    /// planners, the band-limited maximum is bit for bit the reference two-transform
    /// implementation's (its band-pass builds its own plans as well). Synthetic record: two
    /// in-band lines, one out of band and LCG noise.
    #[test]
    fn separate_plans_give_the_band_limited_maximum_bit_for_bit_at_bluestein_lengths() {
        let dt = 1e-4;
        let q = 20;
        let mut lcg: u64 = 3;
        for m in [1009usize, 1019, 58_307] {
            let x: Vec<f64> = (0..m)
                .map(|i| {
                    lcg = lcg
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let t = (i * q) as f64 * dt;
                    0.8 * (2.0 * PI * 4.0 * t).sin()
                        + 0.5 * (2.0 * PI * 9.0 * t + 1.0).sin()
                        + 0.4 * (2.0 * PI * 60.0 * t).sin()
                        + 0.3 * ((lcg >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
                })
                .collect();
            let a = band_limited_max(&x, dt * q as f64, q, m * q, 0.5, 10.0);
            let b = band_limited_max_two_ffts(&x, dt * q as f64, q, m * q, 0.5, 10.0);
            assert_eq!(a.to_bits(), b.to_bits(), "m = {m}: {a} against {b}");
            assert!(
                a > 0.5,
                "m = {m}: the in-band lines are in the maximum ({a})"
            );
        }
    }

    /// Heap bytes the stream holds (the capacity of every vector in it), except the decimated
    /// whole-record signals; the FFT plans (fixed by the segment length) are not counted.
    fn heap_bytes_except_record(s: &MetricsStream) -> usize {
        let f = std::mem::size_of::<f64>();
        let d = &s.record;
        let welch = |w: &WelchStream| {
            (w.window.capacity() + w.ring.capacity() + w.psd.capacity()) * f
                + w.buf.capacity() * std::mem::size_of::<Complex<f64>>()
        };
        d.taps.capacity() * f
            + (d.head.capacity() + d.ring.capacity()) * std::mem::size_of::<[f64; 3]>()
            + welch(&s.welch)
            + s.frame_welch.iter().map(welch).sum::<usize>()
            + s.yq.iter().map(|y| y.ring.capacity() * f).sum::<usize>()
    }

    /// Heap bytes the stream holds, the decimated record (of the current window) included.
    fn heap_bytes(s: &MetricsStream) -> usize {
        heap_bytes_except_record(s)
            + s.record
                .mid
                .iter()
                .map(|m| m.capacity() * std::mem::size_of::<f64>())
                .sum::<usize>()
    }

    /// Memory independent of the run's length: after 1, 4 and 16 simulated seconds at
    /// the shipped 0.1 ms step, the stream's heap except the decimated record is the same to the
    /// byte (Welch ring and segment, Y/Q rings, FIR state), for the whole-record Sperling index
    /// and frame maxima (`sperling_window_s = 0`); the decimated record holds one sample
    /// per `q` measured samples per signal (counted from the stream's own decimation factor) in
    /// exactly that capacity, reserved at the start from the known length. Fails if anything in
    /// the stream keeps a value per step, or if the record is grown by reallocation.
    /// Feeds `n` samples `dt` apart of the memory tests' synthetic run: carbody 0.3 m/s² at
    /// 1.8 Hz, frames 0.8 m/s² at 4 Hz and 0.6 m/s² at 7.3 Hz, wheel forces at 1.8 Hz, no dampers.
    fn push_sines(s: &mut MetricsStream, n: usize, dt: f64) {
        let d = [DamperSignals::default(); 4];
        let mut v = VehicleSignals {
            speed_m_per_s: 55.6,
            wheel_vertical_force_n: [100e3; 8],
            ..VehicleSignals::default()
        };
        for i in 0..n {
            let t = i as f64 * dt;
            v.carbody_lateral_accel_m_per_s2 = [0.3 * (2.0 * PI * 1.8 * t).sin(), 0.0];
            v.frame_lateral_accel_m_per_s2 = [
                0.8 * (2.0 * PI * 4.0 * t).sin(),
                0.6 * (2.0 * PI * 7.3 * t).sin(),
            ];
            v.wheel_lateral_force_n = [20e3 * (2.0 * PI * 1.8 * t).sin(); 8];
            s.push(&v, &d);
        }
    }

    #[test]
    fn only_the_decimated_record_grows_with_the_run() {
        let dt = 1e-4;
        {
            let window_s = 0.0;
            let opts = MetricsOptions {
                sperling_window_s: window_s,
                welch_segment_s: 0.5,
                skip_initial_s: 0.2,
                ..MetricsOptions::default()
            };
            let mut fixed_part = Vec::new();
            for n in [10_000usize, 40_000, 160_000] {
                let mut s = MetricsStream::with_length(&opts, dt, Some(n)).unwrap();
                push_sines(&mut s, n, dt);
                let q = s.decimation();
                let measured = n - (opts.skip_initial_s / dt).round() as usize;
                let expected = measured.div_ceil(q);
                // The records' samples computed when the record ends (wrapped centres) are not
                // in them yet: at most one filter length's worth of decimated samples.
                let pending = s.record.taps.len().div_ceil(q);
                for (k, r) in s.record.mid.iter().enumerate() {
                    assert!(
                        r.len() <= expected && r.len() + pending >= expected,
                        "window {window_s} s, {n} samples, signal {k}: {} decimated samples held, {expected} expected (q = {q})",
                        r.len()
                    );
                    // Reserved once from the known length: never reallocated (a grown record
                    // leaves its old blocks resident in the allocator's heap).
                    assert_eq!(
                        r.capacity(),
                        expected,
                        "window {window_s} s, {n} samples, signal {k}: capacity {} for {expected} samples",
                        r.capacity()
                    );
                }
                fixed_part.push(heap_bytes_except_record(&s));
                s.finish().unwrap();
            }
            assert!(
                fixed_part.iter().all(|b| *b == fixed_part[0]),
                "window {window_s} s: the stream's heap besides the record changed with the length: {fixed_part:?} bytes after 1, 4, 16 s"
            );
        }
    }

    /// Windowed metrics (`sperling_window_s` > 0): after 1, 4 and 16 windows of 0.5 s
    /// (and half a window more, so a window is being filled) at the shipped 0.1 ms step, the
    /// stream's whole heap — the current window's decimated record included — is the same to
    /// the byte, and that record's capacity is one window's decimated samples (5000 / q), reserved
    /// once and reused. Fails if anything is kept per step or per window (a window's record not
    /// reused, a per-window value stored, a vector grown), and checks that the windows were
    /// evaluated (the running maxima are set).
    #[test]
    fn windowed_stream_memory_is_one_window_at_any_length() {
        let dt = 1e-4;
        let opts = MetricsOptions {
            sperling_window_s: 0.5,
            welch_segment_s: 0.5,
            skip_initial_s: 0.2,
            ..MetricsOptions::default()
        };
        let nw = 5000;
        let mut heap = Vec::new();
        for windows in [1usize, 4, 16] {
            let n = 2000 + windows * nw + nw / 2;
            let mut s = MetricsStream::with_length(&opts, dt, Some(n)).unwrap();
            let q = s.decimation();
            assert_eq!(nw % q, 0, "q = {q} divides the window's samples");
            push_sines(&mut s, n, dt);
            assert_eq!(s.windows, windows);
            assert!(
                s.ride_max > 0.0 && s.frame_max.iter().all(|f| *f > 0.3),
                "windows evaluated: {} {:?}",
                s.ride_max,
                s.frame_max
            );
            for (k, r) in s.record.mid.iter().enumerate() {
                assert_eq!(
                    r.capacity(),
                    nw / q,
                    "{windows} windows, signal {k}: capacity {} for a window of {} decimated samples",
                    r.capacity(),
                    nw / q
                );
            }
            heap.push(heap_bytes(&s));
            s.finish().unwrap();
        }
        assert!(
            heap.iter().all(|b| *b == heap[0]),
            "the stream's heap changed with the number of windows: {heap:?} bytes after 1, 4, 16 windows"
        );
    }

    /// The per-signal decimated records are those of the interleaved record they replaced: a
    /// three-signal decimator gives, per signal, exactly the outputs of a one-signal decimator
    /// of that signal alone, for records shorter than the filter (fewer wrapped centres than
    /// reserved), of its length and long, aligned and not.
    #[test]
    fn per_signal_records_equal_single_signal_decimation() {
        let dt = 1e-4;
        let (sig, _) = broadband(dt, 20_000, 9);
        let probe = Decimator::<1>::new(40, dt, 40.0);
        let l = probe.taps.len();
        for n in [1usize, 39, 40, l / 2, l, l + 1, 3 * l + 17, 20_000] {
            let mut three = Decimator::<3>::new(40, dt, 40.0);
            let mut one: [Decimator<1>; 3] =
                std::array::from_fn(|_| Decimator::<1>::new(40, dt, 40.0));
            for s in &sig[..n] {
                let v = [
                    s.carbody_lateral_accel_m_per_s2[0],
                    s.frame_lateral_accel_m_per_s2[0],
                    s.frame_lateral_accel_m_per_s2[1],
                ];
                three.push(v);
                for k in 0..3 {
                    one[k].push([v[k]]);
                }
            }
            let out = three.finish();
            for (k, d) in one.into_iter().enumerate() {
                let [single] = d.finish();
                assert_eq!(single.len(), n.div_ceil(40), "n {n}");
                assert!(
                    out[k]
                        .iter()
                        .zip(&single)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                        && out[k].len() == single.len(),
                    "n {n}, signal {k}"
                );
            }
        }
    }

    /// The skip leaves a record the stream treats as if cut by hand (zero history), and a record
    /// too short for a Welch segment is the batch's error.
    #[test]
    fn skip_and_too_short_records_as_the_batch() {
        let dt = 1e-3;
        let (sig, d) = broadband(dt, 14_000, 5);
        let opts = MetricsOptions::default();
        let cut = MetricsOptions {
            skip_initial_s: 0.0,
            ..opts
        };
        assert_eq!(
            run_stream(&sig, &d, dt, &opts),
            run_stream(&sig[2000..], &d[2000..], dt, &cut)
        );
        let mut s = MetricsStream::new(&opts, dt).unwrap();
        for (v, x) in sig[..9000].iter().zip(&d) {
            s.push(v, x);
        }
        let e = s.finish().unwrap_err().to_string();
        assert!(
            e.contains("Welch segment") && e.contains("7000") && e.contains("8000"),
            "{e}"
        );
    }
}
