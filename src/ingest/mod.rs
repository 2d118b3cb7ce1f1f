//! Reading recordings (MCAP, ROS 2 bags, ROS 1 bags) and decoding their messages.
pub mod decode;
