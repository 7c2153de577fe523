//! A quantity over a 1-D or 2-D grid of designs, in parallel ([`crate::atlas::run`]).

use super::{Design, Evaluator, Param};
use crate::atlas::{self, Atlas, Axis, RunOptions};

/// The evaluator's quantity at every cell of `xs × ys`: cell `(x, y)` is `base` with
/// parameter `x_param` set to `x` and, for a 2-D atlas, `y`'s parameter set to `y`, then the
/// evaluator's ties applied ([`Evaluator::eval_at`]: `NaN` for a design it rejects). A 1-D
/// atlas (`y` is `None`) has the single second axis value 0, named `(none)`. `opts` carries
/// the cancel flag and the progress callback.
pub fn atlas(
    ev: &Evaluator,
    base: &Design,
    x_param: Param,
    xs: Axis,
    y: Option<(Param, Axis)>,
    opts: RunOptions<'_>,
) -> Atlas {
    let (y_param, ys) = match y {
        Some((p, a)) => (Some(p), a),
        None => (None, Axis::single("(none)", 0.0)),
    };
    atlas::run(
        ev.label(),
        xs,
        ys,
        |x, y| match y_param {
            Some(p) => ev.eval_at(base, &[(x_param, x), (p, y)]),
            None => ev.eval_at(base, &[(x_param, x)]),
        },
        opts,
    )
}
