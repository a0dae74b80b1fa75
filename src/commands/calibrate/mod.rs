//! `aim calibrate`: the speaker+mic frequency response, the clean-space direct path, the room.
pub mod direct;
pub mod response;
pub mod room;
