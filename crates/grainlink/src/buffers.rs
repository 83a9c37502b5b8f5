//! Buffers rebuilt now and then inside the time loop (the cell grid, the
//! chunk tables) grow with room to spare, so that a count that creeps up
//! from one rebuild to the next does not reallocate each time
//! (tests/no_allocation.rs).

/// Makes room in `v` for `n` items: when its capacity is short, a quarter
/// more than `n`. Keeps the items it holds.
pub(crate) fn reserve_with_room<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve_exact((n + n / 4).saturating_sub(v.len()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn room_is_a_quarter_more_when_short_and_nothing_when_not() {
        let mut v: Vec<u32> = vec![1, 2, 3];
        reserve_with_room(&mut v, 100);
        assert!(v.capacity() >= 125 && v == [1, 2, 3]);
        let cap = v.capacity();
        reserve_with_room(&mut v, 110);
        assert_eq!(v.capacity(), cap, "enough room: no reallocation");
    }
}
