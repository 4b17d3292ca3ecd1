//! `$INSUNITS` (drawing units) to millimetres.

/// Millimetres per drawing unit for an `$INSUNITS` code, with the unit's name. `None` for 0
/// (unitless) and for codes the DXF reference does not define.
pub(crate) fn insunits_to_mm(code: i16) -> Option<(f64, &'static str)> {
    Some(match code {
        1 => (25.4, "inches"),
        2 => (304.8, "feet"),
        3 => (1_609_344.0, "miles"),
        4 => (1.0, "millimetres"),
        5 => (10.0, "centimetres"),
        6 => (1000.0, "metres"),
        7 => (1.0e6, "kilometres"),
        8 => (25.4e-6, "microinches"),
        9 => (0.0254, "mils"),
        10 => (914.4, "yards"),
        11 => (1.0e-7, "angstroms"),
        12 => (1.0e-6, "nanometres"),
        13 => (1.0e-3, "microns"),
        14 => (100.0, "decimetres"),
        15 => (1.0e4, "decametres"),
        16 => (1.0e5, "hectometres"),
        17 => (1.0e12, "gigametres"),
        18 => (1.495_978_707e14, "astronomical units"),
        19 => (9.460_730_472_580_8e18, "light years"),
        20 => (3.085_677_581_491_367e19, "parsecs"),
        21 => (1_200_000.0 / 3937.0, "US survey feet"),
        22 => (100_000.0 / 3937.0, "US survey inches"),
        23 => (3_600_000.0 / 3937.0, "US survey yards"),
        24 => (6_336_000_000.0 / 3937.0, "US survey miles"),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn common_units() {
        assert_eq!(insunits_to_mm(4), Some((1.0, "millimetres")));
        assert_eq!(insunits_to_mm(1).unwrap().0, 25.4);
        assert_eq!(insunits_to_mm(6).unwrap().0, 1000.0);
        assert!((insunits_to_mm(21).unwrap().0 - 304.800_609_6).abs() < 1e-6);
        assert_eq!(insunits_to_mm(0), None);
        assert_eq!(insunits_to_mm(99), None);
    }
}
