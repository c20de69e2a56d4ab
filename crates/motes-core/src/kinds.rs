//! The one list of kinds: every force and collider type declared once, with
//! its parameters (name, meaning, unit, default, limits), next to its code.
//!
//! A type declares itself by implementing [`Declared`]: a [`Spec`] and a
//! constructor from [`Params`]. The registries [`FORCES`] and
//! [`COLLIDERS`] list the declared types; the Python binding, its stubs,
//! the scene format, the scene builder and the viewer's parameter panel are
//! all made from them, so a new kind is its code, its declaration and one
//! line in a registry.

use motes_ode::Real;

pub use crate::collide::COLLIDERS;
pub use crate::emit::emitter::{EMITTERS, EmitterKind};
pub use crate::force::FORCES;
pub use crate::life::{KILLS, KillKind};
use crate::{Collider, Force, MotesError};

/// What a parameter holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// A number.
    Number,
    /// A vector of `dim` numbers.
    Vector,
    /// One number for all items, or one per item (per spring).
    PerItem,
    /// Pairs of particle indices, `(m, 2)`: the items of the kind.
    Pairs,
    /// Points, `(n, 3)`: a mesh's vertices.
    Points,
    /// Triangles, `(m, 3)`: three indices into a [`Points`](Self::Points)
    /// parameter each.
    Triangles,
    /// A particle index.
    Index,
    /// One of a few names.
    Choice(&'static [&'static str]),
    /// A name (an attribute's: `[a-z][a-z0-9_]{0,63}`); its default is a
    /// [`ParamDefault::Choice`].
    Name,
    /// A yes or no; its default is a [`ParamDefault::Flag`].
    Flag,
    /// A rotation as a unit quaternion `(w, x, y, z)` (four numbers,
    /// whatever the dimension).
    Quaternion,
    /// Three numbers whatever the dimension (an angular velocity (wx, wy,
    /// wz): in 2-D about z).
    Triple,
    /// Keys of a motion over time: a list of [`Keyframe`]s (a time, and
    /// optionally a position and a rotation); its default is
    /// [`ParamDefault::Derived`] (none: no motion).
    Keys,
}

impl ParamKind {
    /// The kind's name, as the binding and the scene format spell it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Number => "number",
            Self::Vector => "vector",
            Self::PerItem => "per_item",
            Self::Pairs => "pairs",
            Self::Points => "points",
            Self::Triangles => "triangles",
            Self::Index => "index",
            Self::Choice(_) => "choice",
            Self::Name => "name",
            Self::Flag => "flag",
            Self::Quaternion => "quaternion",
            Self::Triple => "triple",
            Self::Keys => "keys",
        }
    }
}

/// The value a parameter takes when it is not given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamDefault {
    /// None: the parameter must be given.
    Required,
    /// Not set: the kind derives it (standard gravity of the system's
    /// dimension; spring rest lengths from the positions; a vortex's axis).
    Derived(&'static str),
    /// A number.
    Number(f64),
    /// One of the choices.
    Choice(&'static str),
    /// A yes or no.
    Flag(bool),
}

/// One parameter of a kind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    /// Its name, as users spell it (`"restitution"`).
    pub name: &'static str,
    /// What it holds.
    pub kind: ParamKind,
    /// Its default.
    pub default: ParamDefault,
    /// The smallest value allowed (numbers and per-item values), inclusive.
    pub min: Option<f64>,
    /// The largest value allowed, inclusive.
    pub max: Option<f64>,
    /// Its unit (`"m/s²"`; `""` for a pure number).
    pub unit: &'static str,
    /// What it means, in a line.
    pub doc: &'static str,
    /// Whether it may change while a simulation runs (the viewer's
    /// parameter panel offers it).
    pub tunable: bool,
}

impl Param {
    /// A required parameter with no limits.
    pub const fn new(
        name: &'static str,
        kind: ParamKind,
        unit: &'static str,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            kind,
            default: ParamDefault::Required,
            min: None,
            max: None,
            unit,
            doc,
            tunable: false,
        }
    }
    /// That may change while a simulation runs.
    pub const fn tunable(mut self) -> Self {
        self.tunable = true;
        self
    }
    /// With a default.
    pub const fn default(mut self, default: ParamDefault) -> Self {
        self.default = default;
        self
    }
    /// With a smallest allowed value.
    pub const fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }
    /// With a largest allowed value.
    pub const fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }
}

/// Which list a kind is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    /// A force object.
    Force,
    /// A collider.
    Collider,
    /// An emitter.
    Emitter,
    /// A kill rule.
    Kill,
}

/// A kind's declaration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// The class name users call (`"Gravity"`).
    pub name: &'static str,
    /// Its `type` in scene files (`"gravity"`).
    pub scene_type: &'static str,
    /// Force or collider.
    pub category: Category,
    /// Whether scene files list it (springs and the mouse spring are made
    /// otherwise: from a scene's spring sets, by the viewer).
    pub in_scenes: bool,
    /// What it does, with its formula.
    pub doc: &'static str,
    /// Its parameters, in the order a call takes them.
    pub params: &'static [Param],
}

impl Spec {
    /// The parameter called `name`.
    pub fn param(&self, name: &str) -> Option<&'static Param> {
        self.params.iter().find(|p| p.name == name)
    }
}

/// A parameter's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Not given, and derived by the kind.
    Unset,
    /// A number.
    Number(f64),
    /// A vector, or per-item values (one value: the same for all).
    Numbers(Vec<f64>),
    /// Particle index pairs.
    Pairs(Vec<[i64; 2]>),
    /// Points, `(n, 3)`.
    Points(Vec<[f64; 3]>),
    /// Triangles of three indices each.
    Triangles(Vec<[i64; 3]>),
    /// A particle index.
    Index(i64),
    /// A choice.
    Choice(String),
    /// A name.
    Name(String),
    /// A yes or no.
    Flag(bool),
    /// Keys of a motion, as given (the kind checks them).
    Keys(Vec<Keyframe>),
}

/// One key of a [`ParamKind::Keys`] parameter, as given: checked by the
/// kind that reads it (times strictly ascending, unit quaternions).
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe {
    /// Its time (s).
    pub t: f64,
    /// Where the kind's reference point is at `t` (m); `None`: where the
    /// kind is given.
    pub center: Option<Vec<f64>>,
    /// Its rotation at `t` from where it is given, a unit quaternion
    /// `(w, x, y, z)`; `None`: none.
    pub rotation: Option<Vec<f64>>,
}

/// The parameters of one instance of a kind, complete (defaults filled in)
/// and in the spec's order.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    spec: &'static Spec,
    values: Vec<Value>,
}

impl Params {
    /// `given` (by name) for `spec`, with the defaults of the others.
    /// Refuses unknown names, missing required ones, and values of the
    /// wrong kind; the kind's constructor checks the ranges.
    pub fn new(spec: &'static Spec, given: Vec<(String, Value)>) -> Result<Self, MotesError> {
        let mut values: Vec<Option<Value>> = vec![None; spec.params.len()];
        for (name, value) in given {
            let Some(i) = spec.params.iter().position(|p| p.name == name) else {
                let valid: Vec<&str> = spec.params.iter().map(|p| p.name).collect();
                return Err(MotesError::parameter(
                    format!("{} {name}", spec.name),
                    format!("is not a parameter (valid: {})", valid.join(", ")),
                    "given",
                ));
            };
            let p = &spec.params[i];
            let fits = matches!(
                (p.kind, &value),
                (ParamKind::Number, Value::Number(_))
                    | (
                        ParamKind::Vector
                            | ParamKind::PerItem
                            | ParamKind::Quaternion
                            | ParamKind::Triple,
                        Value::Numbers(_)
                    )
                    | (ParamKind::Flag, Value::Flag(_))
                    | (ParamKind::PerItem, Value::Number(_))
                    | (ParamKind::Pairs, Value::Pairs(_))
                    | (ParamKind::Points, Value::Points(_))
                    | (ParamKind::Triangles, Value::Triangles(_))
                    | (ParamKind::Index, Value::Index(_))
                    | (ParamKind::Choice(_), Value::Choice(_))
                    | (ParamKind::Name, Value::Name(_))
                    | (ParamKind::Keys, Value::Keys(_))
            ) || (value == Value::Unset
                && matches!(p.default, ParamDefault::Derived(_)));
            if !fits {
                return Err(MotesError::parameter(
                    format!("{} {name}", spec.name),
                    format!("must be a {}", p.kind.name()),
                    format!("{value:?}"),
                ));
            }
            if let (ParamKind::Choice(choices), Value::Choice(c)) = (p.kind, &value)
                && !choices.contains(&c.as_str())
            {
                let quoted: Vec<String> = choices.iter().map(|c| format!("'{c}'")).collect();
                return Err(MotesError::parameter(
                    format!("{} {name}", spec.name),
                    format!("must be {}", quoted.join(" or ")),
                    format!("{c:?}"),
                ));
            }
            values[i] = Some(match value {
                Value::Number(x) if p.kind == ParamKind::PerItem => Value::Numbers(vec![x]),
                v => v,
            });
        }
        let values = values
            .into_iter()
            .zip(spec.params)
            .map(|(v, p)| match (v, p.default) {
                (Some(v), _) => Ok(v),
                (None, ParamDefault::Required) => Err(MotesError::parameter(
                    format!("{} {}", spec.name, p.name),
                    "is required",
                    "nothing",
                )),
                (None, ParamDefault::Derived(_)) => Ok(Value::Unset),
                (None, ParamDefault::Number(x)) if p.kind == ParamKind::PerItem => {
                    Ok(Value::Numbers(vec![x]))
                }
                (None, ParamDefault::Number(x)) => Ok(Value::Number(x)),
                (None, ParamDefault::Choice(c)) if p.kind == ParamKind::Name => {
                    Ok(Value::Name(c.to_owned()))
                }
                (None, ParamDefault::Choice(c)) => Ok(Value::Choice(c.to_owned())),
                (None, ParamDefault::Flag(b)) => Ok(Value::Flag(b)),
            })
            .collect::<Result<_, _>>()?;
        let params = Self { spec, values };
        params.check_ranges()?;
        Ok(params)
    }

    /// Every number within its parameter's declared limits.
    fn check_ranges(&self) -> Result<(), MotesError> {
        for (p, v) in self.iter() {
            let (x, indexed): (&[f64], bool) = match v {
                Value::Number(x) => (std::slice::from_ref(x), false),
                Value::Numbers(x) if p.kind == ParamKind::PerItem => (x, x.len() > 1),
                _ => continue,
            };
            for (i, &x) in x.iter().enumerate() {
                let low = p.min.is_some_and(|m| !(x >= m));
                let high = p.max.is_some_and(|m| !(x <= m));
                if !(low || high || !x.is_finite()) {
                    continue;
                }
                let what = if indexed {
                    format!("{} {}[{i}]", self.spec.name, p.name)
                } else {
                    format!("{} {}", self.spec.name, p.name)
                };
                let rule = match (p.min, p.max) {
                    (Some(lo), Some(hi)) => format!("must be in [{lo}, {hi}]"),
                    (Some(lo), None) => format!("must be finite and >= {lo}"),
                    (None, Some(hi)) => format!("must be finite and <= {hi}"),
                    (None, None) => "must be finite".to_owned(),
                };
                return Err(MotesError::parameter(what, rule, x));
            }
        }
        Ok(())
    }

    /// The kind these are parameters of.
    pub fn spec(&self) -> &'static Spec {
        self.spec
    }

    /// Every parameter with its value, in the spec's order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static Param, &Value)> {
        self.spec.params.iter().zip(&self.values)
    }

    /// The value of `name` (which the kind's spec declares).
    pub fn get(&self, name: &str) -> &Value {
        let i = self
            .spec
            .params
            .iter()
            .position(|p| p.name == name)
            .unwrap_or_else(|| panic!("{} declares no parameter {name}", self.spec.name));
        &self.values[i]
    }

    /// A number parameter, as `T`.
    pub fn number<T: Real>(&self, name: &str) -> T {
        match self.get(name) {
            Value::Number(x) => T::lit(*x),
            other => panic!("{} {name} is not a number: {other:?}", self.spec.name),
        }
    }

    /// A vector or per-item parameter as `T`s; `None` when unset.
    pub fn numbers<T: Real>(&self, name: &str) -> Option<Vec<T>> {
        match self.get(name) {
            Value::Numbers(x) => Some(x.iter().map(|&v| T::lit(v)).collect()),
            Value::Number(x) => Some(vec![T::lit(*x)]),
            Value::Unset => None,
            other => panic!("{} {name} is not numbers: {other:?}", self.spec.name),
        }
    }

    /// A keys parameter; `None` when unset.
    pub fn keys(&self, name: &str) -> Option<&[Keyframe]> {
        match self.get(name) {
            Value::Keys(k) => Some(k),
            Value::Unset => None,
            other => panic!("{} {name} is not keys: {other:?}", self.spec.name),
        }
    }

    /// A pairs parameter.
    pub fn pairs(&self, name: &str) -> &[[i64; 2]] {
        match self.get(name) {
            Value::Pairs(p) => p,
            other => panic!("{} {name} is not pairs: {other:?}", self.spec.name),
        }
    }

    /// A points parameter.
    pub fn points(&self, name: &str) -> &[[f64; 3]] {
        match self.get(name) {
            Value::Points(p) => p,
            other => panic!("{} {name} is not points: {other:?}", self.spec.name),
        }
    }

    /// A triangles parameter.
    pub fn triangles(&self, name: &str) -> &[[i64; 3]] {
        match self.get(name) {
            Value::Triangles(t) => t,
            other => panic!("{} {name} is not triangles: {other:?}", self.spec.name),
        }
    }

    /// An index parameter.
    pub fn index(&self, name: &str) -> i64 {
        match self.get(name) {
            Value::Index(i) => *i,
            other => panic!("{} {name} is not an index: {other:?}", self.spec.name),
        }
    }

    /// A flag parameter.
    pub fn flag(&self, name: &str) -> bool {
        match self.get(name) {
            Value::Flag(b) => *b,
            other => panic!("{} {name} is not a flag: {other:?}", self.spec.name),
        }
    }

    /// A choice parameter.
    pub fn choice(&self, name: &str) -> &str {
        match self.get(name) {
            Value::Choice(c) => c,
            other => panic!("{} {name} is not a choice: {other:?}", self.spec.name),
        }
    }
}

/// A type that declares itself: its [`Spec`] and how to make it from
/// [`Params`] (checked: the constructor refuses values out of range).
pub trait Declared: Sized {
    /// The declaration.
    const SPEC: Spec;
    /// An instance for a `dim`-dimensional system from `params` (of
    /// [`SPEC`](Declared::SPEC)).
    fn from_params(params: &Params, dim: usize) -> Result<Self, MotesError>;
}

/// Makes a force of float type `T` from parameters, for a system of a
/// dimension.
pub type MakeForce<T> = fn(&Params, usize) -> Result<Box<dyn Force<T>>, MotesError>;

/// Makes a collider of float type `T` from parameters, for a system of a
/// dimension.
pub type MakeCollider<T> = fn(&Params, usize) -> Result<Box<dyn Collider<T>>, MotesError>;

/// A force kind: its declaration and its constructors in both float types.
pub struct ForceKind {
    /// The declaration.
    pub spec: &'static Spec,
    /// Makes an `f64` instance.
    pub f64: MakeForce<f64>,
    /// Makes an `f32` instance.
    pub f32: MakeForce<f32>,
}

/// A collider kind: its declaration and its constructors.
pub struct ColliderKind {
    /// The declaration.
    pub spec: &'static Spec,
    /// Makes an `f64` instance.
    pub f64: MakeCollider<f64>,
    /// Makes an `f32` instance.
    pub f32: MakeCollider<f32>,
}

/// Registry entries for declared types generic over the float type.
macro_rules! kinds {
    ($entry:ident; $($t:ident),* $(,)?) => {
        &[$($entry {
            spec: &<$t<f64> as Declared>::SPEC,
            // made and checked in f64, then converted (and checked again):
            // a parameter is rounded once, whatever the system's type
            f64: |p, d| Ok(Box::new(<$t<f64> as Declared>::from_params(p, d)?.cast::<f64>()?)),
            f32: |p, d| Ok(Box::new(<$t<f64> as Declared>::from_params(p, d)?.cast::<f32>()?)),
        }),*]
    };
}
pub(crate) use kinds;

/// The force kind called `name` (its class name or its scene type).
pub fn force_kind(name: &str) -> Option<&'static ForceKind> {
    FORCES
        .iter()
        .find(|k| k.spec.name == name || k.spec.scene_type == name)
}

/// Every declaration: forces, colliders, emitters, kill rules.
pub fn all_specs() -> impl Iterator<Item = &'static Spec> {
    FORCES
        .iter()
        .map(|k| k.spec)
        .chain(COLLIDERS.iter().map(|k| k.spec))
        .chain(EMITTERS.iter().map(|k| k.spec))
        .chain(KILLS.iter().map(|k| k.spec))
}

/// The collider kind called `name` (its class name or its scene type).
pub fn collider_kind(name: &str) -> Option<&'static ColliderKind> {
    COLLIDERS
        .iter()
        .find(|k| k.spec.name == name || k.spec.scene_type == name)
}
