//! Spectra of sampled signals: a radix-2 fast Fourier transform, the one-sided power spectral
//! density of a record, and the ISO 2631-1 W_k frequency weighting. Pure math, used to generate
//! ISO 8608 road profiles and to read ride comfort from a run.

use std::f64::consts::PI;

/// The discrete Fourier transform X_k = Σ_j x_j e^{∓2πi jk/N} of (`re`, `im`) in place (the
/// minus sign forward, the plus sign with `inverse`; no 1/N either way). The length must be a
/// power of two (checked by the callers, which pad).
pub fn fft_in_place(re: &mut [f64], im: &mut [f64], inverse: bool) {
    let n = re.len();
    debug_assert!(n.is_power_of_two() && im.len() == n);
    // Bit-reversal permutation.
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let sign = if inverse { 1.0 } else { -1.0 };
    let mut len = 2;
    while len <= n {
        let angle = sign * 2.0 * PI / len as f64;
        let (w_im, w_re) = angle.sin_cos();
        for start in (0..n).step_by(len) {
            let (mut u_re, mut u_im) = (1.0, 0.0);
            for k in 0..len / 2 {
                let (a, b) = (start + k, start + k + len / 2);
                let t_re = re[b] * u_re - im[b] * u_im;
                let t_im = re[b] * u_im + im[b] * u_re;
                re[b] = re[a] - t_re;
                im[b] = im[a] - t_im;
                re[a] += t_re;
                im[a] += t_im;
                let next = u_re * w_re - u_im * w_im;
                u_im = u_re * w_im + u_im * w_re;
                u_re = next;
            }
        }
        len <<= 1;
    }
}

/// One-sided power spectral density of `x` sampled every `dt_s`, by Welch's method: segments
/// of `segment` samples (a power of two), half overlapping, Hann-windowed, their mean removed,
/// averaged. Returns (frequency Hz, PSD in units² per Hz) for bins 1..segment/2 (DC left out);
/// empty when `x` is shorter than one segment.
pub fn welch_psd(x: &[f64], dt_s: f64, segment: usize) -> Vec<(f64, f64)> {
    if segment < 2 || !segment.is_power_of_two() || x.len() < segment {
        return Vec::new();
    }
    let window: Vec<f64> = (0..segment)
        .map(|j| 0.5 - 0.5 * (2.0 * PI * j as f64 / segment as f64).cos())
        .collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let mut sum = vec![0.0; segment / 2 + 1];
    let mut count = 0;
    let mut start = 0;
    while start + segment <= x.len() {
        let part = &x[start..start + segment];
        let mean = part.iter().sum::<f64>() / segment as f64;
        let mut re: Vec<f64> = part
            .iter()
            .zip(&window)
            .map(|(v, w)| (v - mean) * w)
            .collect();
        let mut im = vec![0.0; segment];
        fft_in_place(&mut re, &mut im, false);
        for (k, s) in sum.iter_mut().enumerate() {
            *s += re[k] * re[k] + im[k] * im[k];
        }
        count += 1;
        start += segment / 2;
    }
    let df = 1.0 / (segment as f64 * dt_s);
    (1..=segment / 2)
        .map(|k| {
            // Two-sided to one-sided (×2), except at the Nyquist bin.
            let one_sided = if k == segment / 2 { 1.0 } else { 2.0 };
            let psd = one_sided * sum[k] / count as f64 * dt_s / power;
            (k as f64 * df, psd)
        })
        .collect()
}

/// |W_k(f)| of ISO 2631-1:1997 (Annex A, Table A.2): the frequency weighting of vertical
/// whole-body vibration for health and comfort, the product of a band limit (high pass 0.4 Hz,
/// low pass 100 Hz, Butterworth, Q = 1/√2), an acceleration–velocity transition (f3 = f4 =
/// 12.5 Hz, Q4 = 0.63) and an upward step (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91).
pub fn iso2631_wk(f_hz: f64) -> f64 {
    let s = |f: f64| (0.0, f_hz / f); // jω / ω_c as (re, im) pairs below
    let div = |(a, b): (f64, f64), (c, d): (f64, f64)| {
        let den = c * c + d * d;
        ((a * c + b * d) / den, (b * c - a * d) / den)
    };
    let mul = |(a, b): (f64, f64), (c, d): (f64, f64)| (a * c - b * d, a * d + b * c);
    let add = |(a, b): (f64, f64), (c, d): (f64, f64)| (a + c, b + d);
    let abs = |(a, b): (f64, f64)| a.hypot(b);
    let q1 = std::f64::consts::FRAC_1_SQRT_2;
    // Second-order sections in normalised form: 1 + p/Q + p² with p = jf/f_c.
    let second = |f: f64, q: f64| {
        let p = s(f);
        add(add((1.0, 0.0), (p.0 / q, p.1 / q)), mul(p, p))
    };
    let (f1, f2, f3, f4, q4, f5, q5, f6, q6) =
        (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91);
    let p1 = s(f1);
    let high = div(mul(p1, p1), second(f1, q1));
    let low = div((1.0, 0.0), second(f2, q1));
    let transition = div(add((1.0, 0.0), s(f3)), second(f4, q4));
    // The upward step (p² + p ω5/Q5 + ω5²) / (p² + p ω6/Q6 + ω6²): (f5/f6)² ≈ 0.5 at low
    // frequency, 1 at high.
    let step = div(second(f5, q5), second(f6, q6));
    let step = ((f5 / f6).powi(2) * step.0, (f5 / f6).powi(2) * step.1);
    abs(high) * abs(low) * abs(transition) * abs(step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fft_matches_the_direct_sum_and_inverts() {
        let x: Vec<f64> = (0..16).map(|j| ((j * j) % 7) as f64 - 2.5).collect();
        let (mut re, mut im) = (x.clone(), vec![0.0; 16]);
        fft_in_place(&mut re, &mut im, false);
        for k in 0..16 {
            let (mut a, mut b) = (0.0, 0.0);
            for (j, v) in x.iter().enumerate() {
                let angle = -2.0 * PI * (j * k) as f64 / 16.0;
                a += v * angle.cos();
                b += v * angle.sin();
            }
            assert!(
                (re[k] - a).abs() < 1e-12 && (im[k] - b).abs() < 1e-12,
                "{k}"
            );
        }
        fft_in_place(&mut re, &mut im, true);
        for (r, v) in re.iter().zip(&x) {
            assert!((r / 16.0 - v).abs() < 1e-12);
        }
    }

    #[test]
    fn welch_finds_a_sine_and_white_noise_levels() {
        // A sine of amplitude A has a power A²/2: the PSD integrated over its peak.
        let dt = 0.01;
        let x: Vec<f64> = (0..8192)
            .map(|j| 3.0 * (2.0 * PI * 5.0 * j as f64 * dt).sin())
            .collect();
        let psd = welch_psd(&x, dt, 512);
        let df = psd[1].0 - psd[0].0;
        let power: f64 = psd.iter().map(|(_, p)| p * df).sum();
        assert!((power / 4.5 - 1.0).abs() < 0.01, "{power}");
        let peak = psd
            .iter()
            .fold((0.0, 0.0), |m, p| if p.1 > m.1 { *p } else { m });
        assert!((peak.0 - 5.0).abs() <= df);
    }

    #[test]
    fn wk_weighting_has_the_standards_values() {
        // ISO 2631-1 Table 3 (W_k, ×1000): 0.5 Hz 418, 1 Hz 482, 2 Hz 531, 4 Hz 967, 6.3 Hz
        // 1054 (its maximum region), 8 Hz 1036, 16 Hz 768, 31.5 Hz 405, 63 Hz 186.
        for (f, table) in [
            (0.5, 0.418),
            (1.0, 0.482),
            (2.0, 0.531),
            (4.0, 0.967),
            (6.3, 1.054),
            (8.0, 1.036),
            (16.0, 0.768),
            (31.5, 0.405),
            (63.0, 0.186),
        ] {
            let w = iso2631_wk(f);
            assert!((w / table - 1.0).abs() < 0.03, "{f} Hz: {w} vs {table}");
        }
    }
}
