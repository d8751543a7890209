//! The live view: a single page (HTML, CSS and JavaScript embedded in the
//! binary, no build step, nothing fetched from elsewhere) that draws the
//! fleet on a map in metres around home and drives it through the control
//! endpoint's routes, fed by a server-sent event stream of compact
//! delta-encoded frames ([`frame`]); and the same page over a recording
//! ([`replay`], `mavswarm view DIR`).
//!
//! The page draws on one canvas (markers as cached sprites, the background
//! and the trails as layers redrawn only when they change) and places the
//! labels so that none overlaps another (priority: selected, failsafe or
//! crashed, kind; count badges where a cell of the screen is crowded); it
//! keeps what it drew in `S.drawn` for the browser tests
//! (`tests/python/test_view.py`). Collisions get a mark of their own that
//! fades; the events panel groups contacts by pair; a replay opens fitted
//! on its first frame and follows `#t=SECONDS` in its address.
//!
//! | route | answer |
//! | --- | --- |
//! | `GET /` | the page |
//! | `GET /view/info` | `{"mode": "live"}` or `{"mode": "replay", …}` |
//! | `GET /view/stream?hz=10` | `text/event-stream`: one frame ([`frame`]) per event at `hz` (1 … 30; default 10) |
//! | `GET /view/world` | home, obstacles, water, terrain heights on a grid |
//! | `GET /view/plans` | per vehicle with one: mission waypoints, current item, fence zones |
//! | `GET /view/replay` | (replay) every vehicle's track and the events |

pub mod frame;
pub mod live;
pub mod replay;

pub use frame::{Decoder, Encoder, FIELDS, SLOW};

/// The page.
pub const INDEX_HTML: &str = include_str!("static/index.html");
/// Its script.
pub const VIEW_JS: &str = include_str!("static/view.js");
/// Its style sheet.
pub const VIEW_CSS: &str = include_str!("static/view.css");

/// The page's three files as routes (`/`, `/view.js`, `/view.css`).
pub fn static_routes<S: Clone + Send + Sync + 'static>() -> axum::Router<S> {
    use axum::http::header::{CACHE_CONTROL, CONTENT_TYPE};
    use axum::routing::get;
    let file = |ty: &'static str, body: &'static str| {
        get(move || async move { ([(CONTENT_TYPE, ty), (CACHE_CONTROL, "no-cache")], body) })
    };
    axum::Router::new()
        .route("/", file("text/html; charset=utf-8", INDEX_HTML))
        .route("/view.js", file("text/javascript; charset=utf-8", VIEW_JS))
        .route("/view.css", file("text/css; charset=utf-8", VIEW_CSS))
}
