//! What the setup file says about the microphones, the channel map it implies, and how a device and
//! a stream format are chosen from what the sound system offers (pure, so that it is tested without
//! a device).

use crate::error::MicError;
use sous_api::MicInfo;

/// The most microphones one configuration reads.
pub const MAX_MICS: usize = 32;
/// The highest device channel index a configuration may name (a 32-channel interface's last).
pub const MAX_CHANNEL: usize = 31;
/// The slowest rate (Hz) accepted: below it a contact's sound is lost.
pub const MIN_RATE: f64 = 8_000.0;
/// The fastest rate (Hz) accepted: the fastest audio interfaces sous expects.
pub const MAX_RATE: f64 = 192_000.0;

/// One microphone: its name in sous and the device channel it is wired to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MicChannel {
    /// The microphone's name (`knife_handle`, `board_a`); monitors see it through
    /// [`sous_api::MicInfo`].
    pub name: String,
    /// The device channel, counted from 0: the interface's input 1 is channel 0.
    pub channel: usize,
}

/// The contact microphones: one multi-channel capture device and the channels read from it.
#[derive(Debug, Clone, PartialEq)]
pub struct MicConfig {
    /// A part of the capture device's name as the sound system lists it (`Scarlett`, `UMC404HD`);
    /// matched without regard to case.
    pub device: String,
    /// The sample rate (Hz) the device must run at; a whole number.
    pub rate: f64,
    /// The microphones, in the order of the interleaved samples of [`sous_api::AudioBlock`].
    pub channels: Vec<MicChannel>,
}

impl MicConfig {
    /// Checks the configuration on its own, before any device is looked at: a device name, a
    /// whole rate in [`MIN_RATE`, `MAX_RATE`], one to [`MAX_MICS`] microphones with distinct
    /// non-empty names on distinct channels up to [`MAX_CHANNEL`].
    pub fn validate(&self) -> Result<(), MicError> {
        let bad = |m: String| Err(MicError::BadConfig(m));
        if self.device.trim().is_empty() {
            return bad("`device` is empty: give a part of the capture device's name".into());
        }
        if !(self.rate.is_finite() && (MIN_RATE..=MAX_RATE).contains(&self.rate)) {
            return bad(format!(
                "`rate` {} Hz is outside {MIN_RATE}-{MAX_RATE} Hz: give the device's rate, such as 48000",
                self.rate
            ));
        }
        if self.rate.fract() != 0.0 {
            return bad(format!(
                "`rate` {} Hz is not a whole number of Hz: give the device's rate, such as 48000",
                self.rate
            ));
        }
        if self.channels.is_empty() {
            return bad("`channels` is empty: list at least one microphone".into());
        }
        if self.channels.len() > MAX_MICS {
            return bad(format!(
                "{} microphones are more than the {MAX_MICS} sous reads: list fewer",
                self.channels.len()
            ));
        }
        for (i, c) in self.channels.iter().enumerate() {
            if c.name.trim().is_empty() {
                return bad(format!("microphone {i} has an empty name: name it"));
            }
            if c.channel > MAX_CHANNEL {
                return bad(format!(
                    "microphone \"{}\" is on channel {}, above the highest channel {MAX_CHANNEL}: \
                     channels count from 0",
                    c.name, c.channel
                ));
            }
            if let Some(first) = self.channels[..i].iter().find(|o| o.name == c.name) {
                return bad(format!(
                    "two microphones are called \"{}\" (channels {} and {}): rename one",
                    c.name, first.channel, c.channel
                ));
            }
            if let Some(first) = self.channels[..i].iter().find(|o| o.channel == c.channel) {
                return bad(format!(
                    "microphones \"{}\" and \"{}\" are both on channel {}: give each its own channel",
                    first.name, c.name, c.channel
                ));
            }
        }
        Ok(())
    }

    /// How many device channels the configuration needs: its highest channel index plus one.
    pub fn required_channels(&self) -> usize {
        self.channels
            .iter()
            .map(|c| c.channel + 1)
            .max()
            .unwrap_or(0)
    }

    /// The microphones as a backend describes them, in order.
    pub fn mic_infos(&self) -> Vec<MicInfo> {
        self.channels
            .iter()
            .map(|c| MicInfo {
                name: c.name.clone(),
            })
            .collect()
    }
}

/// Which device channels, in which order, become sous's channels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelMap {
    device_channels: usize,
    picks: Box<[usize]>,
}

impl ChannelMap {
    /// The map of a validated configuration onto a device with `device_channels` interleaved
    /// channels.
    pub fn new(
        config: &MicConfig,
        device: &str,
        device_channels: usize,
    ) -> Result<ChannelMap, MicError> {
        config.validate()?;
        let wanted = config.required_channels();
        if wanted > device_channels {
            return Err(MicError::TooFewChannels {
                device: device.into(),
                wanted,
                has: device_channels,
            });
        }
        Ok(ChannelMap {
            device_channels,
            picks: config.channels.iter().map(|c| c.channel).collect(),
        })
    }

    /// The interleaved channel count of the device's frames.
    pub fn device_channels(&self) -> usize {
        self.device_channels
    }

    /// The device channel of each of sous's channels, in order.
    pub fn picks(&self) -> &[usize] {
        &self.picks
    }

    /// The number of sous's channels.
    pub fn channels(&self) -> usize {
        self.picks.len()
    }
}

/// A sample format a device offers, as far as sous cares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SampleKind {
    /// 32-bit float.
    F32,
    /// 64-bit float.
    F64,
    /// Signed 32-bit integer.
    I32,
    /// Signed 16-bit integer.
    I16,
    /// Unsigned 16-bit integer (offset binary).
    U16,
    /// Anything else (named for the message).
    Other(&'static str),
}

impl SampleKind {
    /// Preference when a device offers several: lower is better; `None` for formats sous does not
    /// read.
    fn rank(self) -> Option<u8> {
        match self {
            SampleKind::F32 => Some(0),
            SampleKind::I32 => Some(1),
            SampleKind::F64 => Some(2),
            SampleKind::I16 => Some(3),
            SampleKind::U16 => Some(4),
            SampleKind::Other(_) => None,
        }
    }

    /// The format's short name (`f32`).
    pub fn name(self) -> &'static str {
        match self {
            SampleKind::F32 => "f32",
            SampleKind::F64 => "f64",
            SampleKind::I32 => "i32",
            SampleKind::I16 => "i16",
            SampleKind::U16 => "u16",
            SampleKind::Other(n) => n,
        }
    }
}

/// One range of stream configurations a device supports: a channel count and format over a range of
/// rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfigRange {
    /// Interleaved channels.
    pub channels: usize,
    /// Lowest rate (Hz).
    pub min_rate: f64,
    /// Highest rate (Hz).
    pub max_rate: f64,
    /// Sample format.
    pub format: SampleKind,
}

/// The stream configuration chosen for a device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChosenConfig {
    /// Interleaved channels the stream will deliver.
    pub channels: usize,
    /// The sample format it will deliver.
    pub format: SampleKind,
}

/// The one device whose name contains `wanted` (case-insensitively), as an index into `names`.
pub fn choose_device(wanted: &str, names: &[String]) -> Result<usize, MicError> {
    let needle = wanted.to_lowercase();
    let hits: Vec<usize> = names
        .iter()
        .enumerate()
        .filter(|(_, n)| n.to_lowercase().contains(&needle))
        .map(|(i, _)| i)
        .collect();
    match hits.as_slice() {
        [] => Err(MicError::NoDevice {
            wanted: wanted.into(),
            available: names.to_vec(),
        }),
        [one] => Ok(*one),
        many => {
            // An exact name wins over names that merely contain it.
            if let Some(exact) = many.iter().find(|&&i| names[i].to_lowercase() == needle) {
                return Ok(*exact);
            }
            Err(MicError::AmbiguousDevice {
                wanted: wanted.into(),
                matches: many.iter().map(|&i| names[i].clone()).collect(),
            })
        }
    }
}

/// The stream configuration for `config` among what the device `device` supports: the rate must be
/// in a range, that range must have enough channels, and its format must be one sous reads. Among
/// those, the best format (f32, i32, f64, i16, u16), then the fewest channels.
pub fn choose_config(
    config: &MicConfig,
    device: &str,
    ranges: &[ConfigRange],
) -> Result<ChosenConfig, MicError> {
    config.validate()?;
    let at_rate: Vec<&ConfigRange> = ranges
        .iter()
        .filter(|r| r.min_rate <= config.rate && config.rate <= r.max_rate)
        .collect();
    if at_rate.is_empty() {
        return Err(MicError::WrongRate {
            device: device.into(),
            wanted: config.rate,
            supported: describe_ranges(ranges),
        });
    }
    let wanted = config.required_channels();
    let wide: Vec<&&ConfigRange> = at_rate.iter().filter(|r| r.channels >= wanted).collect();
    if wide.is_empty() {
        return Err(MicError::TooFewChannels {
            device: device.into(),
            wanted,
            has: at_rate.iter().map(|r| r.channels).max().unwrap_or(0),
        });
    }
    wide.iter()
        .filter_map(|r| r.format.rank().map(|rank| (rank, r.channels, r)))
        .min_by_key(|(rank, channels, _)| (*rank, *channels))
        .map(|(_, _, r)| ChosenConfig {
            channels: r.channels,
            format: r.format,
        })
        .ok_or_else(|| {
            let mut formats: Vec<&str> = wide.iter().map(|r| r.format.name()).collect();
            formats.sort_unstable();
            formats.dedup();
            MicError::UnsupportedFormat {
                device: device.into(),
                formats: formats.join(", "),
            }
        })
}

/// What a device supports, for people: `44100-48000 Hz with 2 channels (f32, i16); …`.
pub fn describe_ranges(ranges: &[ConfigRange]) -> String {
    if ranges.is_empty() {
        return "no input configuration at all".into();
    }
    let mut groups: Vec<(f64, f64, usize, Vec<&str>)> = Vec::new();
    for r in ranges {
        match groups
            .iter_mut()
            .find(|g| g.0 == r.min_rate && g.1 == r.max_rate && g.2 == r.channels)
        {
            Some(g) => {
                if !g.3.contains(&r.format.name()) {
                    g.3.push(r.format.name());
                }
            }
            None => groups.push((r.min_rate, r.max_rate, r.channels, vec![r.format.name()])),
        }
    }
    groups
        .iter()
        .map(|(lo, hi, ch, formats)| {
            let rates = if lo == hi {
                format!("{lo} Hz")
            } else {
                format!("{lo}-{hi} Hz")
            };
            format!("{rates} with {ch} channels ({})", formats.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(channels: &[(&str, usize)]) -> MicConfig {
        MicConfig {
            device: "Scarlett".into(),
            rate: 48_000.0,
            channels: channels
                .iter()
                .map(|(n, c)| MicChannel {
                    name: (*n).into(),
                    channel: *c,
                })
                .collect(),
        }
    }

    #[test]
    fn validate_accepts_a_plain_config_and_names_each_mistake() {
        let ok = config(&[("knife", 0), ("board_a", 3)]);
        assert_eq!(ok.validate(), Ok(()));
        assert_eq!(ok.required_channels(), 4);
        assert_eq!(ok.mic_infos()[1].name, "board_a");

        let dup_channel = config(&[("knife", 1), ("board", 1)]);
        assert!(
            matches!(dup_channel.validate(), Err(MicError::BadConfig(m)) if m.contains("both on channel 1"))
        );
        let dup_name = config(&[("knife", 0), ("knife", 1)]);
        assert!(
            matches!(dup_name.validate(), Err(MicError::BadConfig(m)) if m.contains("two microphones are called \"knife\""))
        );
        assert!(
            matches!(config(&[]).validate(), Err(MicError::BadConfig(m)) if m.contains("`channels` is empty"))
        );
        let mut fractional = config(&[("knife", 0)]);
        fractional.rate = 44_100.5;
        assert!(
            matches!(fractional.validate(), Err(MicError::BadConfig(m)) if m.contains("not a whole number"))
        );
        fractional.rate = f64::NAN;
        assert!(matches!(fractional.validate(), Err(MicError::BadConfig(_))));
        let mut no_device = config(&[("knife", 0)]);
        no_device.device = " ".into();
        assert!(
            matches!(no_device.validate(), Err(MicError::BadConfig(m)) if m.contains("`device` is empty"))
        );
    }

    #[test]
    fn channel_map_checks_the_device_width() {
        let c = config(&[("a", 4), ("b", 1)]);
        let map = ChannelMap::new(&c, "dev", 6).unwrap();
        assert_eq!(map.picks(), &[4, 1]);
        assert_eq!(map.device_channels(), 6);
        assert_eq!(
            ChannelMap::new(&c, "dev", 4),
            Err(MicError::TooFewChannels {
                device: "dev".into(),
                wanted: 5,
                has: 4
            })
        );
    }

    #[test]
    fn choose_device_matches_a_substring_without_case() {
        let names = vec![
            "HDA Intel PCH".to_string(),
            "Scarlett 4i4 USB".to_string(),
            "USB Audio CODEC".to_string(),
        ];
        assert_eq!(choose_device("scarlett", &names), Ok(1));
        assert!(matches!(
            choose_device("Focusrite", &names),
            Err(MicError::NoDevice { available, .. }) if available == names
        ));
        assert!(matches!(
            choose_device("USB", &names),
            Err(MicError::AmbiguousDevice { matches, .. }) if matches.len() == 2
        ));
        let exact = vec!["USB".to_string(), "USB Audio".to_string()];
        assert_eq!(choose_device("usb", &exact), Ok(0));
    }

    fn range(channels: usize, lo: f64, hi: f64, format: SampleKind) -> ConfigRange {
        ConfigRange {
            channels,
            min_rate: lo,
            max_rate: hi,
            format,
        }
    }

    #[test]
    fn choose_config_prefers_f32_then_fewest_channels() {
        let c = config(&[("a", 0), ("b", 3)]);
        let ranges = [
            range(8, 44_100.0, 96_000.0, SampleKind::I16),
            range(8, 44_100.0, 96_000.0, SampleKind::F32),
            range(4, 44_100.0, 96_000.0, SampleKind::F32),
            range(2, 44_100.0, 96_000.0, SampleKind::F32),
        ];
        assert_eq!(
            choose_config(&c, "dev", &ranges),
            Ok(ChosenConfig {
                channels: 4,
                format: SampleKind::F32
            })
        );
        let ints = [range(4, 48_000.0, 48_000.0, SampleKind::I16)];
        assert_eq!(
            choose_config(&c, "dev", &ints).map(|x| x.format),
            Ok(SampleKind::I16)
        );
    }

    #[test]
    fn choose_config_says_why_nothing_fits() {
        let c = config(&[("a", 0), ("b", 3)]);
        let slow = [range(4, 8_000.0, 44_100.0, SampleKind::F32)];
        match choose_config(&c, "dev", &slow) {
            Err(MicError::WrongRate {
                wanted, supported, ..
            }) => {
                assert_eq!(wanted, 48_000.0);
                assert_eq!(supported, "8000-44100 Hz with 4 channels (f32)");
            }
            other => panic!("{other:?}"),
        }
        let narrow = [
            range(2, 48_000.0, 48_000.0, SampleKind::F32),
            range(8, 96_000.0, 96_000.0, SampleKind::F32),
        ];
        assert_eq!(
            choose_config(&c, "dev", &narrow),
            Err(MicError::TooFewChannels {
                device: "dev".into(),
                wanted: 4,
                has: 2
            })
        );
        let odd = [range(4, 48_000.0, 48_000.0, SampleKind::Other("i24"))];
        assert!(matches!(
            choose_config(&c, "dev", &odd),
            Err(MicError::UnsupportedFormat { formats, .. }) if formats == "i24"
        ));
    }
}
