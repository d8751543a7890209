//! PARAM_SET through an endpoint, as a GCS sends it.

use mavlink::MavHeader;
use mavswarm::link::Endpoint;
use mavswarm::link::dialect::*;
use mavswarm::link::ids::LinkIndex;
use mavswarm::world::World;

pub const GCS: MavHeader = MavHeader {
    system_id: 255,
    component_id: 190,
    sequence: 0,
};

pub fn param_set(name: &str, value: f32, kind: MavParamType) -> MavMessage {
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 1,
        param_id: name.into(),
        param_type: kind,
    })
}

/// The value echoed for a PARAM_SET, decoded per flavor.
pub fn set(ep: &mut Endpoint, w: &mut World, name: &str, value: f64, kind: MavParamType) -> f64 {
    let wire = ep.params.encode(kind, value);
    let mut out = Vec::new();
    ep.handle(
        &mut w.agents[0],
        &GCS,
        &param_set(name, wire, kind),
        LinkIndex::GCS,
        &mut out,
    );
    match out.as_slice() {
        // A refused value also gets PARAM_ERROR (VALUE_OUT_OF_RANGE).
        [(_, MavMessage::PARAM_VALUE(p))]
        | [
            (_, MavMessage::PARAM_VALUE(p)),
            (_, MavMessage::PARAM_ERROR(_)),
        ] => {
            assert_eq!(p.param_id.to_str().unwrap(), name);
            assert_eq!(p.param_type, kind, "{name}");
            ep.params.decode(p.param_type, p.param_value)
        }
        other => panic!("{name}: {other:?}"),
    }
}
