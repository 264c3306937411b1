//! A declaration that cannot be built (a panic while building it, at the first
//! `fmi2Instantiate`) is reported through the logger the importer passed, at that call and at
//! every later one, with the reason; fmi2Instantiate returns NULL and nothing crosses the C ABI.
#![allow(unsafe_code)]

use aerial_arm_fmi2::{Api, Built, Described, Slave, SlaveError, Values};
use aerial_arm_fmu_testkit::Status;
use aerial_arm_fmu_testkit::ffi::fmi2CoSimulation;
use aerial_arm_fmu_testkit::log::{Logbook, callbacks};

struct Undeclarable;

static DECLARATION: Built<Described> = Built::new();

impl Slave for Undeclarable {
    fn described() -> &'static Described {
        DECLARATION.get(|| panic!("unit `furlong` is not in the unit table"))
    }
    fn build(_: &Values, _: f64) -> Result<Self, SlaveError> {
        Ok(Undeclarable)
    }
    fn calculate(&mut self, _: &mut Values, _: f64) -> Result<(), SlaveError> {
        Ok(())
    }
    fn do_step(&mut self, _: &mut Values, _: f64, _: f64) -> Result<(), SlaveError> {
        Ok(())
    }
    fn save(&self) -> Vec<u8> {
        Vec::new()
    }
    fn restore(&mut self, _: &[u8]) -> Result<(), SlaveError> {
        Ok(())
    }
}

#[test]
fn a_declaration_that_cannot_be_built_is_logged_at_every_instantiate() {
    let api = Api::of::<Undeclarable>();
    for attempt in 0..2 {
        let book = Box::<Logbook>::default();
        let cb = callbacks(true, book.environment());
        // SAFETY: valid strings and callbacks for the call; the FMU copies what it keeps.
        let c = unsafe {
            (api.instantiate)(
                c"broken".as_ptr(),
                fmi2CoSimulation,
                c"{00000000-0000-0000-0000-000000000000}".as_ptr(),
                std::ptr::null(),
                &cb,
                0,
                0,
            )
        };
        assert!(
            c.is_null(),
            "attempt {attempt}: an instance without a declaration"
        );
        let records = book.records();
        assert_eq!(records.len(), 1, "attempt {attempt}: {records:?}");
        let r = &records[0];
        assert_eq!(r.status(), Status::Error);
        assert_eq!(r.instance.as_deref(), Some("broken"));
        assert_eq!(r.category.as_deref(), Some("logStatusError"));
        let m = r.message.as_deref().unwrap_or_default();
        assert!(
            m.contains("declaration cannot be built") && m.contains("furlong"),
            "attempt {attempt}: {m}"
        );
    }
}
