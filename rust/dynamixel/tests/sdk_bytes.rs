//! This crate's encoders produce exactly the bytes the ROBOTIS dynamixel-sdk sends for the
//! same operations (`sdk_packets.txt`, captured from the SDK and re-checked against it by
//! `tests/test_dynamixel_sdk.py`).

#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use dynamixel::bus::encode_goals;
use dynamixel::protocol;

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn our_bytes_equal_the_sdks() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/sdk_packets.txt"
    ))
    .unwrap();
    let sdk: Vec<String> = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| l.split('|').nth(1).unwrap().trim().to_owned())
        .collect();
    let goals: Vec<(u8, u16, u16)> = (1..=18u8)
        .map(|id| (id, 300 + 10 * u16::from(id), 100 + u16::from(id)))
        .collect();
    let mut sync = Vec::new();
    encode_goals(&mut sync, &goals).unwrap();
    let ours = vec![
        protocol::ping(1).unwrap(),
        protocol::read(1, 0, 2).unwrap(),
        protocol::read(1, 36, 2).unwrap(),
        protocol::write(3, 24, &[1]).unwrap(),
        protocol::write(3, 30, &protocol::word(512)).unwrap(),
        protocol::write(1, 30, &protocol::word(512)).unwrap(),
        sync,
        protocol::reg_write(2, 30, &[0x00, 0x02]).unwrap(),
        protocol::action(protocol::BROADCAST_ID).unwrap(),
        protocol::reset(18).unwrap(),
    ];
    let ours: Vec<String> = ours.iter().map(|p| hex(p)).collect();
    assert_eq!(ours, sdk);
}
