//! Small vector helpers over the rows of `n × dim` arrays.

use motes_ode::Real;

/// Dot product of two rows.
#[inline(always)]
pub(crate) fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    a.iter().zip(b).fold(T::zero(), |s, (&a, &b)| s + a * b)
}

/// Euclidean length of a row.
#[inline(always)]
pub(crate) fn norm<T: Real>(a: &[T]) -> T {
    dot(a, a).sqrt()
}

/// Checks that every value is finite; names the first bad row.
pub(crate) fn check_finite<T: Real>(
    what: &str,
    a: &[T],
    dim: usize,
) -> Result<(), crate::MotesError> {
    match a.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(crate::MotesError::NonFinite {
            what: what.to_owned(),
            index: i / dim.max(1),
            value: a[i].to_f64_lossy(),
        }),
    }
}

/// Checks a vector parameter: 2 or 3 finite components.
pub(crate) fn check_vector<T: Real>(what: &str, a: &[T]) -> Result<(), crate::MotesError> {
    if !(a.len() == 2 || a.len() == 3) {
        return Err(crate::MotesError::Shape {
            what: what.to_owned(),
            expected: "(2,) or (3,)".to_owned(),
            got: format!("({},)", a.len()),
        });
    }
    if a.iter().any(|x| !x.is_finite()) {
        return Err(crate::MotesError::parameter(
            what,
            "must be finite",
            format!("{:?}", a),
        ));
    }
    Ok(())
}

/// Checks that a vector parameter has the system's dimension.
pub(crate) fn check_dim(what: &str, len: usize, dim: usize) -> Result<(), crate::MotesError> {
    if len == dim {
        Ok(())
    } else {
        Err(crate::MotesError::Shape {
            what: what.to_owned(),
            expected: format!("({dim},) to match the {dim}-D system"),
            got: format!("({len},)"),
        })
    }
}

/// Checks a scalar parameter: finite and at least `min`.
pub(crate) fn check_at_least<T: Real>(what: &str, x: T, min: f64) -> Result<(), crate::MotesError> {
    if x.is_finite() && x.to_f64_lossy() >= min {
        Ok(())
    } else {
        Err(crate::MotesError::parameter(
            what,
            format!("must be finite and >= {min}"),
            x,
        ))
    }
}

/// Equal steps covering `duration` (s) for a fixed-step integrator: `(n, h)`
/// with `n = ⌈duration/dt⌉` steps of `h = duration/n ≤ dt`; `n = 0` for a
/// zero duration. Refuses a missing or non-positive `dt` and a negative or
/// non-finite duration.
pub(crate) fn fixed_steps<T: Real>(
    duration: T,
    kind: motes_ode::IntegratorKind,
    dt: Option<T>,
) -> Result<(u64, T), crate::MotesError> {
    check_duration(duration)?;
    let dt = dt.ok_or_else(|| {
        crate::MotesError::parameter(
            "dt",
            format!(
                "is needed by the fixed-step integrator {kind} (only rk45 picks its own steps)"
            ),
            "None",
        )
    })?;
    if !(dt > T::zero() && dt.is_finite()) {
        return Err(crate::MotesError::Ode(
            motes_ode::OdeError::InvalidStepSize {
                dt: dt.to_f64_lossy(),
            },
        ));
    }
    if duration == T::zero() {
        return Ok((0, dt));
    }
    let n = (duration / dt).ceil().to_f64_lossy().max(1.0);
    crate::interrupt::check_steps(n, "duration / dt")?;
    let n = n as u64;
    Ok((n, duration / T::lit(n as f64)))
}

/// Checks a duration (s): finite and non-negative.
pub(crate) fn check_duration<T: Real>(duration: T) -> Result<(), crate::MotesError> {
    if duration >= T::zero() && duration.is_finite() {
        Ok(())
    } else {
        Err(crate::MotesError::parameter(
            "duration",
            "must be finite and >= 0",
            duration,
        ))
    }
}

/// Converts values to another float type (rounding to nearest for `f32`).
pub(crate) fn cast_all<T: Real, U: Real>(x: &[T]) -> Vec<U> {
    x.iter().map(|&v| U::lit(v.to_f64_lossy())).collect()
}

/// Converts one value to another float type.
pub(crate) fn cast<T: Real, U: Real>(x: T) -> U {
    U::lit(x.to_f64_lossy())
}
