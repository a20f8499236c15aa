//! What a person looks at: learning curves ([`plot`]) and the 3D episode replay page ([`html`]).

pub mod html;
pub mod plot;
