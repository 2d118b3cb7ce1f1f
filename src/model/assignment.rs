//! The optimal one-to-one assignment every matching of this crate uses: tracks to detections
//! (perception), realized bricks to target bricks and evaluation's truth to estimates (replay).
//! Hand-written (Hungarian method with potentials, the textbook O(n³) form): the matrices are a
//! few dozen rows, and the crates that offer it take integer costs or bring a solver framework.

/// The minimum-cost one-to-one assignment of rows to columns over the allowed (`Some`) costs:
/// the most pairs first, then the least summed cost (Hungarian method with potentials,
/// O(rows² · columns)). Each row's column, `None` for a row left unpaired.
pub fn assign(costs: &[Vec<Option<f64>>], columns: usize) -> Vec<Option<usize>> {
    let rows = costs.len();
    if rows == 0 || columns == 0 {
        return vec![None; rows];
    }
    if rows > columns {
        let transposed: Vec<Vec<Option<f64>>> = (0..columns)
            .map(|j| (0..rows).map(|i| allowed(costs, i, j)).collect())
            .collect();
        let mut by_row = vec![None; rows];
        for (j, i) in assign(&transposed, rows).into_iter().enumerate() {
            if let Some(i) = i {
                by_row[i] = Some(j);
            }
        }
        return by_row;
    }
    // A forbidden pair costs more than any set of allowed pairs could, so the optimum uses as
    // few of them as possible (they are dropped afterwards).
    let largest = (0..rows)
        .flat_map(|i| (0..columns).filter_map(move |j| allowed(costs, i, j)))
        .fold(0.0_f64, f64::max);
    let forbidden = 1.0 + 2.0 * rows as f64 * largest;
    let cost = |i: usize, j: usize| allowed(costs, i, j).unwrap_or(forbidden);
    // 1-based as in the textbook formulation: row 0 and column 0 are the virtual start.
    let mut u = vec![0.0; rows + 1];
    let mut v = vec![0.0; columns + 1];
    let mut row_of = vec![0usize; columns + 1];
    let mut way = vec![0usize; columns + 1];
    for i in 1..=rows {
        row_of[0] = i;
        let mut j0 = 0;
        let mut min_to = vec![f64::INFINITY; columns + 1];
        let mut used = vec![false; columns + 1];
        loop {
            used[j0] = true;
            let i0 = row_of[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=columns {
                if !used[j] {
                    let reduced = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if reduced < min_to[j] {
                        min_to[j] = reduced;
                        way[j] = j0;
                    }
                    if min_to[j] < delta {
                        delta = min_to[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=columns {
                if used[j] {
                    u[row_of[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_to[j] -= delta;
                }
            }
            j0 = j1;
            if j0 == 0 || row_of[j0] == 0 {
                break;
            }
        }
        while j0 != 0 {
            let j1 = way[j0];
            row_of[j0] = row_of[j1];
            j0 = j1;
        }
    }
    let mut by_row = vec![None; rows];
    for (j, &i) in row_of.iter().enumerate().skip(1) {
        if i != 0 && allowed(costs, i - 1, j - 1).is_some() {
            by_row[i - 1] = Some(j - 1);
        }
    }
    by_row
}

/// The cost of pair (`i`, `j`) when it is allowed and finite.
fn allowed(costs: &[Vec<Option<f64>>], i: usize, j: usize) -> Option<f64> {
    costs
        .get(i)
        .and_then(|row| row.get(j))
        .copied()
        .flatten()
        .filter(|c| c.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignment_pairs_the_most_rows_where_nearest_first_would_not() {
        // Nearest first takes (0, 0) at cost 1 and leaves row 1 unpaired; the optimum pairs
        // both rows, (0, 1) and (1, 0), at cost 5.
        let costs = vec![vec![Some(1.0), Some(3.0)], vec![Some(2.0), None]];
        assert_eq!(assign(&costs, 2), [Some(1), Some(0)]);
    }

    #[test]
    fn assignment_minimises_the_summed_cost_and_leaves_forbidden_pairs_out() {
        let costs = vec![
            vec![Some(4.0), Some(1.0), Some(3.0)],
            vec![Some(2.0), Some(0.0), Some(5.0)],
            vec![Some(3.0), Some(2.0), Some(2.0)],
        ];
        // The textbook example: 1 + 2 + 2 = 5.
        assert_eq!(assign(&costs, 3), [Some(1), Some(0), Some(2)]);
        let costs = vec![
            vec![None, None],
            vec![Some(0.5), None],
            vec![None, Some(0.1)],
        ];
        assert_eq!(assign(&costs, 2), [None, Some(0), Some(1)]);
        assert_eq!(assign(&[vec![None]], 1), [None]);
        assert_eq!(assign(&[], 3), Vec::<Option<usize>>::new());
        assert_eq!(assign(&[vec![], vec![]], 0), [None, None]);
        let nan = vec![vec![Some(f64::NAN), Some(1.0)]];
        assert_eq!(assign(&nan, 2), [Some(1)]);
    }
}
