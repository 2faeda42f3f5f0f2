//! Every diagnostic code, in one registry: a code is named here once and used by name
//! (`codes::E0102`), so a misspelt code does not compile and `tests/architecture.rs` can ask
//! that each has a golden case. Letters: E spec, W warning, B BIF, X XDSL, T trace, L flight
//! log, S simulate world.

macro_rules! codes {
    ($($code:ident)*) => {
        $(#[allow(missing_docs)] pub const $code: &str = stringify!($code);)*
        /// Every code, sorted.
        pub const ALL: &[&str] = &[$(stringify!($code)),*];
    };
}

codes! {
    B0001 B0002 B0003 B0004 B0005 B0006 B0007 B0008 B0009 B0010 B0011 B0012 B0013 B0014 B0015
    B0016 B0017 B0018 B0019 E0000 E0001 E0002 E0100 E0101 E0102 E0103 E0104 E0105 E0106 E0107
    E0108 E0110 E0111 E0112 E0113 E0114 E0115 E0116 E0117 E0118 E0120 E0130 E0131 E0132
    E0133 E0134 E0135 E0136 E0137 E0138 E0139 E0140 E0141 E0142 E0143 E0144 E0145 E0146 E0147
    E0148 E0149 E0150 E0151 E0152 E0153 E0154 E0155 E0156 E0157 E0158 E0159 E0160 E0161 E0162
    E0163 E0164 E0165 E0166 E0167 E0170 E0171 E0172 E0173 E0174 E0175 E0176 E0177 E0178 L0001 L0002 S0001 T0001 W0001 W0002 W0003 W0004 W0005 W0006 X0001
    X0002 X0003 X0004 X0005 X0006 X0007 X0008 X0009 X0010
}

/// Lowering errors about something absent or unknown. After a syntax error they are
/// usually caused by the item that failed to parse, so `pipeline` does not report them then.
pub const CASCADE: &[&str] = &[E0102, E0106, E0114, E0120, E0139, E0140, E0143, E0153, E0154];
