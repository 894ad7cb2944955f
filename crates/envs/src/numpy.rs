//! NumPy's float64 sum, bit for bit: `np.sum` adds pairwise (8 running sums for blocks of up
//! to 128, halves above), which rounds differently from a plain left-to-right sum once there
//! are 8 or more terms (Ant's 8 actions, its 84 contact forces).

/// `np.sum(x)` for a contiguous float64 array.
pub fn sum(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 8 {
        x.iter().fold(0.0, |s, v| s + v)
    } else if n <= 128 {
        let mut r = [0.0; 8];
        r.copy_from_slice(&x[..8]);
        let mut i = 8;
        while i + 8 <= n {
            for k in 0..8 {
                r[k] += x[i + k];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for v in &x[i..] {
            res += v;
        }
        res
    } else {
        let half = n / 2;
        let half = half - half % 8;
        sum(&x[..half]) + sum(&x[half..])
    }
}

/// `np.sum(np.square(x))`.
pub fn sum_of_squares(x: &[f64]) -> f64 {
    let sq: Vec<f64> = x.iter().map(|v| v * v).collect();
    sum(&sq)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_terms_add_pairwise() {
        // 1e16 + 1 + ... : left to right loses every 1; pairwise keeps some.
        let x = [1e16, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let left_to_right = x.iter().fold(0.0, |s, v| s + v);
        assert_eq!(left_to_right, 1e16);
        // ((1e16 + 1) + (1 + 1)) + ((1 + 1) + (1 + 1)) = (1e16 + 2) + 4
        assert_eq!(sum(&x), 1e16 + 6.0);
        assert_eq!(sum(&[1.0, 2.0, 3.0]), 6.0);
    }
}
