//! A minimal one-shot driver for ADC1 (stm32f7xx-hal 0.8 only ships its ADC driver for the
//! F765/767/769, not the F746): 12-bit single conversions started by software.

use stm32f7xx_hal::pac::{ADC1, ADC_COMMON};
use stm32f7xx_hal::rcc::{Enable, APB2};

/// Longest a conversion may take before the reading is given up, in status polls.
const CONVERSION_POLLS: u32 = 10_000;
/// 480-cycle sample time on every channel (SMPx = 0b111): a strain-gauge amplifier is slow.
const SMP_480_CYCLES_ALL: u32 = 0x3FFF_FFFF;

pub struct OneShotAdc {
    adc: ADC1,
}

impl OneShotAdc {
    /// Power ADC1 up: clock /4 from APB2 (27 MHz at 108 MHz APB2), 12-bit, right aligned.
    pub fn new(adc: ADC1, common: &ADC_COMMON, apb2: &mut APB2) -> Self {
        ADC1::enable(apb2);
        common.ccr.modify(|_, w| w.adcpre().div4());
        // SAFETY: every 3-bit SMPx field accepts all values; 0b111 selects 480 cycles.
        adc.smpr1
            .write(|w| unsafe { w.bits(SMP_480_CYCLES_ALL & 0x07FF_FFFF) });
        adc.smpr2.write(|w| unsafe { w.bits(SMP_480_CYCLES_ALL) });
        adc.cr1.modify(|_, w| w.res().twelve_bit());
        adc.cr2.modify(|_, w| w.adon().set_bit().align().right());
        OneShotAdc { adc }
    }

    /// Convert one channel (0..=18); `None` if the conversion does not finish.
    pub fn read(&mut self, channel: u8) -> Option<u16> {
        // SAFETY: SQ1 is a 5-bit channel number; the channels used are 3, 10 and 13.
        self.adc
            .sqr3
            .write(|w| unsafe { w.sq1().bits(channel & 0x1F) });
        self.adc.sqr1.modify(|_, w| w.l().bits(0));
        self.adc.cr2.modify(|_, w| w.swstart().set_bit());
        for _ in 0..CONVERSION_POLLS {
            if self.adc.sr.read().eoc().bit_is_set() {
                return Some(self.adc.dr.read().data().bits());
            }
        }
        None
    }
}
