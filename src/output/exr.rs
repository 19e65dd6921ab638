//! EXR render passes: one single-part scanline file, a channel per pass.
//!
//! [`PassImage`] collects the selected channels of a render, rows in order, as flat
//! sample vectors (f32, f16 with `--half`, u32 for ids), and writes them with the
//! `exr` crate. Two things that crate needs, or it fails or panics: the channel list is
//! sorted with `AnyChannels::sort`, and every channel holds exactly width × height
//! samples, which is checked here instead of letting the writer panic. Lines are
//! written in increasing order so the file does not depend on the thread count.
//! Channel names, groups and miss values are in [`channels`].

pub mod channels;

use crate::Error;
use crate::output::{Destination, PixelSample};
use channels::{Channel, Layout, Value};
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Blocks, Compression, Encoding, FlatSamples, Image,
    Layer, LayerAttributes, LineOrder, SmallVec, Text, WritableImage, f16,
};
use std::path::Path;

/// The EXR compression methods (`--compression`): lossless but for `Pxr24` (lossy
/// for f32) and `B44`/`B44a` (lossy, for half floats).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExrCompression {
    None,
    Rle,
    /// ZIP, one scanline per block.
    Zips,
    /// ZIP, sixteen scanlines per block.
    #[default]
    Zip,
    Piz,
    Pxr24,
    B44,
    B44a,
}

impl ExrCompression {
    fn to_exr(self) -> Compression {
        match self {
            ExrCompression::None => Compression::Uncompressed,
            ExrCompression::Rle => Compression::RLE,
            ExrCompression::Zips => Compression::ZIP1,
            ExrCompression::Zip => Compression::ZIP16,
            ExrCompression::Piz => Compression::PIZ,
            ExrCompression::Pxr24 => Compression::PXR24,
            ExrCompression::B44 => Compression::B44,
            ExrCompression::B44a => Compression::B44A,
        }
    }
}

/// One channel's samples.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    F32(Vec<f32>),
    F16(Vec<f16>),
    U32(Vec<u32>),
}

impl Samples {
    fn len(&self) -> usize {
        match self {
            Samples::F32(v) => v.len(),
            Samples::F16(v) => v.len(),
            Samples::U32(v) => v.len(),
        }
    }

    fn push(&mut self, value: Value) {
        match (self, value) {
            (Samples::F32(v), Value::Float(x)) => v.push(x),
            (Samples::F16(v), Value::Float(x)) => v.push(f16::from_f32(x)),
            (Samples::U32(v), Value::Id(x)) => v.push(x),
            _ => unreachable!("a channel's samples have its type"),
        }
    }

    fn flat(self) -> FlatSamples {
        match self {
            Samples::F32(v) => FlatSamples::F32(v),
            Samples::F16(v) => FlatSamples::F16(v),
            Samples::U32(v) => FlatSamples::U32(v),
        }
    }
}

/// Bytes one pixel takes in memory for these channels.
pub fn bytes_per_pixel(channels: &[Channel], half: bool) -> u64 {
    channels
        .iter()
        .map(|c| if c.is_id() || !half { 4 } else { 2 })
        .sum()
}

/// The selected channels of a render, filled row by row.
pub struct PassImage {
    width: usize,
    height: usize,
    channels: Vec<(Channel, Samples)>,
    /// Extra string attributes of the header.
    texts: Vec<(String, String)>,
}

impl PassImage {
    pub fn new(width: u32, height: u32, channels: &[Channel], half: bool) -> PassImage {
        let n = width as usize * height as usize;
        let channels = channels
            .iter()
            .map(|&c| {
                let s = match (c.is_id(), half) {
                    (true, _) => Samples::U32(Vec::with_capacity(n)),
                    (false, true) => Samples::F16(Vec::with_capacity(n)),
                    (false, false) => Samples::F32(Vec::with_capacity(n)),
                };
                (c, s)
            })
            .collect();
        PassImage {
            width: width as usize,
            height: height as usize,
            channels,
            texts: Vec::new(),
        }
    }

    /// Adds a string attribute to the header (e.g. `raypickCamera`).
    pub fn set_text(&mut self, name: &str, value: &str) {
        self.texts.push((name.to_string(), value.to_string()));
    }

    /// Appends the next pixels, in row-major order.
    pub fn push(&mut self, samples: &[PixelSample]) {
        for (channel, data) in &mut self.channels {
            for s in samples {
                data.push(channel.value(s));
            }
        }
    }

    /// Writes the EXR to `path`, or to stdout for `-` (written to memory first:
    /// the format needs to seek).
    pub fn write(
        self,
        path: &Path,
        layout: Layout,
        compression: ExrCompression,
    ) -> Result<(), Error> {
        let image = self.into_image(layout, compression.to_exr())?;
        let fail = |e: exr::error::Error| Error::io(path, std::io::Error::other(e.to_string()));
        if path == Path::new("-") {
            let mut bytes = std::io::Cursor::new(Vec::new());
            image.write().to_buffered(&mut bytes).map_err(fail)?;
            let mut out = Destination::stdout();
            out.write(bytes.get_ref())?;
            return out.finish();
        }
        image.write().to_file(path).map_err(fail)
    }

    fn into_image(
        self,
        layout: Layout,
        compression: Compression,
    ) -> Result<Image<Layer<AnyChannels<FlatSamples>>>, Error> {
        let expected = self.width * self.height;
        let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
        for (channel, data) in self.channels {
            if data.len() != expected {
                return Err(Error::usage(format!(
                    "internal error: channel {} has {} samples, not {expected}",
                    channel.name(layout),
                    data.len()
                )));
            }
            list.push(AnyChannel::new(channel.name(layout), data.flat()));
        }
        let encoding = Encoding {
            compression,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        };
        let mut attributes = LayerAttributes {
            software_name: Some(Text::from("raypick")),
            ..LayerAttributes::default()
        };
        for (name, value) in &self.texts {
            attributes.other.insert(
                Text::from(name.as_str()),
                AttributeValue::Text(Text::from(value.as_str())),
            );
        }
        if layout == Layout::Blender {
            // The header attribute Blender itself writes into multilayer files.
            attributes.other.insert(
                Text::from("BlenderMultiChannel"),
                AttributeValue::Text(Text::from("Blender V2.55.1 and newer")),
            );
        }
        let layer = Layer::new(
            (self.width, self.height),
            attributes,
            encoding,
            AnyChannels::sort(list),
        );
        Ok(Image::from_layer(layer))
    }
}
