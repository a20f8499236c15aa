//! What a person looks at: learning curves ([`plot`]), the 3D episode replay page ([`html`]), pictures of
//! the scenes ([`render`]) and their animations ([`gif`]).

pub mod gif;
pub mod html;
pub mod plot;
pub mod render;
