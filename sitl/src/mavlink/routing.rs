//! MAVLink routing between links, as ArduPilot's `MAVLink_routing` does it: a companion on one
//! link and ground stations on others see each other's messages through the autopilot.
//!
//! Every frame received teaches a route (its sender's system and component → the link it came
//! in on). Then, for the frame's target (from its `target_system`/`target_component` fields):
//! - addressed to this vehicle alone: nothing is forwarded;
//! - broadcast (no target, or system 0): forwarded to every other link that has a route;
//! - addressed to another system or component: forwarded to the links with a matching route;
//! - HEARTBEAT: forwarded to every other link, except links on which that sender is itself heard.
//!
//! Frames are forwarded unchanged (the sender's ids and sequence), never back to their own link.

use super::outbox::LinkId;

/// ArduPilot's routing table holds 20 routes; more are not learned.
const MAX_ROUTES: usize = 20;

/// A system and component heard on a link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Route {
    system: u8,
    component: u8,
    link: LinkId,
}

/// The routing table of one vehicle.
#[derive(Debug, Clone)]
pub struct Router {
    /// This vehicle's own ids: frames claiming them are loops, never routes.
    own: (u8, u8),
    routes: Vec<Route>,
}

impl Router {
    /// An empty table for the vehicle with `system` and `component` ids.
    pub fn new(system: u8, component: u8) -> Self {
        Self { own: (system, component), routes: Vec::new() }
    }

    /// The vehicle's ids changed (SYSID_THISMAV); routes learned for the new ones are dropped.
    pub fn set_own(&mut self, system: u8, component: u8) {
        self.own = (system, component);
        self.routes.retain(|r| (r.system, r.component) != (system, component));
    }

    /// Records that `system`/`component` is reachable over `link`.
    pub fn learn(&mut self, link: LinkId, system: u8, component: u8) {
        if (system, component) == self.own || system == 0 {
            return;
        }
        let route = Route { system, component, link };
        if !self.routes.contains(&route) && self.routes.len() < MAX_ROUTES {
            self.routes.push(route);
        }
    }

    /// Forgets the routes over a link that closed.
    pub fn link_closed(&mut self, link: LinkId) {
        self.routes.retain(|r| r.link != link);
    }

    /// The links a frame that came in on `from` goes on to, written to `out` (cleared first).
    /// `sender` is the frame's system and component, `target` its target fields (`None` when the
    /// message has none), `links` every open link.
    pub fn forward(
        &self,
        from: LinkId,
        sender: (u8, u8),
        is_heartbeat: bool,
        target: Option<(u8, u8)>,
        links: impl IntoIterator<Item = LinkId>,
        out: &mut Vec<LinkId>,
    ) {
        out.clear();
        if is_heartbeat {
            let heard_there = |l: LinkId| {
                self.routes.iter().any(|r| r.link == l && (r.system, r.component) == sender)
            };
            out.extend(links.into_iter().filter(|&l| l != from && !heard_there(l)));
            return;
        }
        let (system, component) = target.unwrap_or((0, 0));
        let broadcast_system = system == 0;
        let broadcast_component = component == 0;
        let ours = system == self.own.0;
        if ours && component == self.own.1 {
            return; // for us alone
        }
        for r in &self.routes {
            let matches = broadcast_system
                || (r.system == system
                    && (broadcast_component || r.component == component || !ours));
            if matches && r.link != from && !out.contains(&r.link) {
                out.push(r.link);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GCS: LinkId = 0;
    const COMPANION: LinkId = 1;
    const UDP: LinkId = 2;
    const ALL: [LinkId; 3] = [GCS, COMPANION, UDP];

    fn router() -> Router {
        let mut r = Router::new(1, 1);
        r.learn(GCS, 255, 190);
        r.learn(COMPANION, 1, 191);
        r
    }

    fn forward(
        r: &Router,
        from: LinkId,
        sender: (u8, u8),
        hb: bool,
        target: Option<(u8, u8)>,
    ) -> Vec<LinkId> {
        let mut out = Vec::new();
        r.forward(from, sender, hb, target, ALL, &mut out);
        out
    }

    #[test]
    fn companion_broadcasts_reach_the_ground_station_only_where_it_was_heard() {
        let r = router();
        // STATUSTEXT has no target: to links with a route, not back, not to a silent UDP link.
        assert_eq!(forward(&r, COMPANION, (1, 191), false, None), vec![GCS]);
        // A heartbeat goes to every other link.
        assert_eq!(forward(&r, COMPANION, (1, 191), true, None), vec![GCS, UDP]);
    }

    #[test]
    fn messages_for_the_vehicle_stay_with_the_vehicle() {
        let r = router();
        assert!(forward(&r, GCS, (255, 190), false, Some((1, 1))).is_empty());
        assert!(forward(&r, COMPANION, (1, 191), false, Some((1, 1))).is_empty());
    }

    #[test]
    fn targeted_messages_follow_their_route() {
        let r = router();
        // The ground station commands the companion (1, 191): to its link only.
        assert_eq!(forward(&r, GCS, (255, 190), false, Some((1, 191))), vec![COMPANION]);
        // Component 0 of our system: every component of ours that has a route.
        assert_eq!(forward(&r, GCS, (255, 190), false, Some((1, 0))), vec![COMPANION]);
        // Another system, any component: where that system was heard.
        assert_eq!(forward(&r, COMPANION, (1, 191), false, Some((255, 0))), vec![GCS]);
        // An unknown system: nowhere.
        assert!(forward(&r, GCS, (255, 190), false, Some((7, 1))).is_empty());
    }

    #[test]
    fn loops_and_closed_links_teach_nothing() {
        let mut r = router();
        r.learn(UDP, 1, 1); // our own ids echoed back
        assert_eq!(forward(&r, COMPANION, (1, 191), false, None), vec![GCS]);
        // A heartbeat is not sent to a link on which its sender is heard (a second path to it).
        r.learn(UDP, 1, 191);
        assert_eq!(forward(&r, COMPANION, (1, 191), true, None), vec![GCS]);
        r.link_closed(GCS);
        assert_eq!(forward(&r, COMPANION, (1, 191), false, None), vec![UDP]);
    }
}
