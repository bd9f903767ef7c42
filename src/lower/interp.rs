//! Interpolation between keyframes: two evaluations of the same actor are
//! blended by their parameters when they have the same structure (the same
//! shape definition, the same primitives); otherwise the frame is a morph.

use super::eval::Eval;
use super::value::{ShapeVal, Value};
use crate::ir::{Rgb, Shape};
use crate::source::Span;

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    if a == b { a } else { a + (b - a) * t }
}

/// Blends two plain values; `None` when they differ in kind or cannot be
/// blended (strings, shapes, booleans that differ).
#[must_use]
pub fn lerp_value(a: &Value, b: &Value, t: f64) -> Option<Value> {
    Some(match (a, b) {
        (Value::Num(x, dx), Value::Num(y, dy)) if dx == dy => Value::Num(lerp(*x, *y, t), *dx),
        (Value::Vector(x, dx), Value::Vector(y, dy)) if dx == dy && x.len() == y.len() => {
            Value::Vector(x.iter().zip(y).map(|(p, q)| lerp(*p, *q, t)).collect(), *dx)
        }
        (Value::Colour(x), Value::Colour(y)) => Value::Colour(Rgb(lerp3(x.0, y.0, t))),
        (Value::List(x), Value::List(y)) if x.len() == y.len() => {
            Value::List(x.iter().zip(y).map(|(p, q)| lerp_value(p, q, t)).collect::<Option<Vec<_>>>()?)
        }
        (x, y) if x == y => x.clone(),
        _ => return None,
    })
}

/// Blends two triples component by component (as a blended move's
/// transforms and colours are).
pub(crate) fn lerp3(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [lerp(a[0], b[0], t), lerp(a[1], b[1], t), lerp(a[2], b[2], t)]
}

fn lerp2(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [lerp(a[0], b[0], t), lerp(a[1], b[1], t)]
}

/// Blends two primitives of the same kind.
fn lerp_prim(a: &Shape, b: &Shape, t: f64) -> Option<Shape> {
    use Shape as S;
    Some(match (a, b) {
        (S::Sphere { radius: r1 }, S::Sphere { radius: r2 }) => S::Sphere { radius: lerp(*r1, *r2, t) },
        (S::Shell { outer: o1, inner: i1 }, S::Shell { outer: o2, inner: i2 }) => {
            S::Shell { outer: lerp(*o1, *o2, t), inner: lerp(*i1, *i2, t) }
        }
        (S::Box { size: s1 }, S::Box { size: s2 }) => S::Box { size: lerp3(*s1, *s2, t) },
        (S::Cylinder { radius: r1, height: h1 }, S::Cylinder { radius: r2, height: h2 }) => {
            S::Cylinder { radius: lerp(*r1, *r2, t), height: lerp(*h1, *h2, t) }
        }
        (S::Cone { radius: r1, height: h1 }, S::Cone { radius: r2, height: h2 }) => {
            S::Cone { radius: lerp(*r1, *r2, t), height: lerp(*h1, *h2, t) }
        }
        (S::Capsule { from: f1, to: t1, radius: r1 }, S::Capsule { from: f2, to: t2, radius: r2 }) => {
            S::Capsule { from: lerp3(*f1, *f2, t), to: lerp3(*t1, *t2, t), radius: lerp(*r1, *r2, t) }
        }
        (S::Torus { major: a1, minor: b1 }, S::Torus { major: a2, minor: b2 }) => {
            S::Torus { major: lerp(*a1, *a2, t), minor: lerp(*b1, *b2, t) }
        }
        (S::Line { from: f1, to: t1 }, S::Line { from: f2, to: t2 }) => {
            S::Line { from: lerp3(*f1, *f2, t), to: lerp3(*t1, *t2, t) }
        }
        (S::Rect { size: s1 }, S::Rect { size: s2 }) => S::Rect { size: lerp2(*s1, *s2, t) },
        (S::Disc { radius: r1 }, S::Disc { radius: r2 }) => S::Disc { radius: lerp(*r1, *r2, t) },
        (S::Polygon { points: p1 }, S::Polygon { points: p2 }) if p1.len() == p2.len() => {
            S::Polygon { points: p1.iter().zip(p2).map(|(a, b)| lerp2(*a, *b, t)).collect() }
        }
        (S::Text { text: x1, size: s1 }, S::Text { text: x2, size: s2 }) if x1 == x2 => {
            S::Text { text: x1.clone(), size: lerp(*s1, *s2, t) }
        }
        (S::Svg { path: p1, sha256: h1, height: s1 }, S::Svg { path: p2, height: s2, .. }) if p1 == p2 => {
            S::Svg { path: p1.clone(), sha256: h1.clone(), height: lerp(*s1, *s2, t) }
        }
        (
            S::Mesh { path: p1, format, sha256, size: s1, centre: c1 },
            S::Mesh { path: p2, size: s2, centre: c2, .. },
        ) if p1 == p2 && c1 == c2 => S::Mesh {
            path: p1.clone(),
            format: *format,
            sha256: sha256.clone(),
            size: match (s1, s2) {
                (Some(x), Some(y)) => Some(lerp(*x, *y, t)),
                (x, y) if x == y => *x,
                _ => return None,
            },
            centre: *c1,
        },
        (x, y) if x == y => x.clone(),
        _ => return None,
    })
}

/// Blends two evaluations of an actor at fraction `t`; `None` when their
/// structures differ (the caller then morphs).
pub fn lerp_shape(ev: &mut Eval<'_>, a: &ShapeVal, b: &ShapeVal, t: f64, span: Span) -> Option<ShapeVal> {
    if a == b {
        return Some(a.clone());
    }
    Some(match (a, b) {
        (ShapeVal::Prim(x), ShapeVal::Prim(y)) => ShapeVal::Prim(lerp_prim(x, y, t)?),
        (
            ShapeVal::Instance { def: d1, args: a1, body: b1, .. },
            ShapeVal::Instance { def: d2, args: a2, body: b2, .. },
        ) if d1 == d2 => {
            // By parameters when every argument blends (a stride angle, a
            // radius); else by the evaluated bodies.
            let args: Option<Vec<Value>> = a1.iter().zip(a2).map(|(x, y)| lerp_value(x, y, t)).collect();
            match args {
                Some(args) if !args.iter().any(|v| matches!(v, Value::Shape(_))) => match ev.reapply(*d1, args, span) {
                    Value::Shape(s) => s,
                    _ => return None,
                },
                _ => lerp_shape(ev, b1, b2, t, span)?,
            }
        }
        (ShapeVal::Union(x), ShapeVal::Union(y)) if x.len() == y.len() => {
            ShapeVal::Union(x.iter().zip(y).map(|(p, q)| lerp_shape(ev, p, q, t, span)).collect::<Option<Vec<_>>>()?)
        }
        (ShapeVal::Translate(o1, s1), ShapeVal::Translate(o2, s2)) => {
            ShapeVal::Translate(lerp3(*o1, *o2, t), Box::new(lerp_shape(ev, s1, s2, t, span)?))
        }
        (ShapeVal::Rotate(o1, s1), ShapeVal::Rotate(o2, s2)) => {
            ShapeVal::Rotate(lerp3(*o1, *o2, t), Box::new(lerp_shape(ev, s1, s2, t, span)?))
        }
        (ShapeVal::Scale(o1, s1), ShapeVal::Scale(o2, s2)) => {
            ShapeVal::Scale(lerp3(*o1, *o2, t), Box::new(lerp_shape(ev, s1, s2, t, span)?))
        }
        (ShapeVal::Colour(c1, s1), ShapeVal::Colour(c2, s2)) => {
            ShapeVal::Colour(Rgb(lerp3(c1.0, c2.0, t)), Box::new(lerp_shape(ev, s1, s2, t, span)?))
        }
        (ShapeVal::Dark(s1), ShapeVal::Dark(s2)) => ShapeVal::Dark(Box::new(lerp_shape(ev, s1, s2, t, span)?)),
        _ => return None,
    })
}
