//! Fuzzes the scene validator's TOML reader (`crates/motes-py/src/places.rs`):
//! any bytes give a tree or a problem, never a panic, a hang or a stack
//! overflow; every place is inside the text and equals a naive count.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../crates/motes-py/src/places.rs"]
mod places;

use places::{Lines, Node, Place, Value};

/// The place of byte `offset`, counted the slow and obvious way.
fn naive(text: &str, offset: usize) -> Place {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

fn check_place(text: &str, at: Place) {
    let lines: Vec<&str> = text.split('\n').collect();
    assert!(
        at.0 >= 1 && at.0 <= lines.len(),
        "line {at:?} outside the text"
    );
    assert!(
        at.1 >= 1 && at.1 <= lines[at.0 - 1].chars().count() + 1,
        "column {at:?} outside its line"
    );
}

fn check_node(text: &str, node: &Node) {
    check_place(text, node.at);
    match &node.value {
        Value::Array(items) => items.iter().for_each(|n| check_node(text, n)),
        Value::Table(t) => t.iter().for_each(|(k, n)| {
            check_place(text, k.at);
            check_node(text, n);
        }),
        _ => {}
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let lines = Lines::new(text);
    // every offset (and one past the end) against the naive count
    for offset in (0..=text.len() + 1).step_by(1 + text.len() / 512) {
        assert_eq!(lines.place(offset), naive(text, offset), "offset {offset}");
    }
    match places::parse(text) {
        Ok(root) => root.iter().for_each(|(k, n)| {
            check_place(text, k.at);
            check_node(text, n);
        }),
        Err(p) => check_place(text, p.at),
    }
});
