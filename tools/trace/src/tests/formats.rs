//! Traces of earlier formats: one the reader refuses, naming its version, and one it
//! reads as it was recorded.

use super::*;

#[test]
fn a_json_trace_of_format_1_is_refused_naming_its_version() {
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let schema = w
        .add_schema("swarmlab.Robots", "jsonschema", b"{}")
        .unwrap();
    let ch = w
        .add_channel(schema, "/robots", "json", &BTreeMap::new())
        .unwrap();
    let mut meta = crate::writer::scenario_metadata(&sample_meta());
    meta.remove("trace_format");
    w.write_metadata(&mcap::records::Metadata {
        name: "scenario".into(),
        metadata: meta,
    })
    .unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        br#"{"tick":0}"#,
    )
    .unwrap();
    w.finish().unwrap();
    let bytes = w.into_inner().into_inner();
    let err = read_trace_bytes(&bytes, Path::new("old.mcap")).unwrap_err();
    assert!(matches!(err, ReadError::Format { found: 1, .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("old.mcap") && text.contains("format version 1") && text.contains("JSON"),
        "{text}"
    );
}

#[test]
fn a_trace_from_before_the_readings_reads_as_it_was_recorded() {
    // The scenario of a trace written before the reading keys existed: no ratio_own or
    // ratio_rule, recorded when the ratio model pushed its own colour and switched
    // probabilistically (today's defaults are none and step).
    let old = "robots = 20\npucks = 50\nsteps = 3000\nagents = 20\nmodel = \"ratio\"\n\
               queue_len = 20\nseed = 1\nschedule = \"0:0.3,1000:0.8,2000:0.5\"\n\
               deadline_ms = 1000\narena_radius = 10.01\n";
    let mut trace = crate::read::Trace::default();
    trace.scenario.insert("scenario_toml".into(), old.into());
    let c = trace.config().unwrap();
    assert_eq!(c.readings, swarmlab_protocol::readings::BEFORE_KEYS);
    assert_ne!(c.readings, swarmlab_protocol::Readings::default());
    // A trace that names its readings keeps them.
    let mut now = crate::read::Trace::default();
    let mut cfg = c.clone();
    cfg.readings = swarmlab_protocol::Readings::default();
    now.scenario.insert("scenario_toml".into(), cfg.to_toml());
    assert_eq!(now.config().unwrap().readings, cfg.readings);
}
