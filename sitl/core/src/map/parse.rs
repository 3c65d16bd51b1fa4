//! Reading map files: TOML (the format is in maps/README.md) into a validated [`Map`].
//!
//! The file is parsed with toml's span-keeping document parser rather than serde derive, so that
//! every error, syntactic or not, names the line (and column) of the key, value or `[[obstacle]]`
//! header at fault.

use std::ops::Range;
use std::path::Path;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::error::{Location, MapError, MapErrorKind};
use super::model::{Arena, Map, Obstacle, ObstacleShape, Spawn};
use super::validate::{self, Culprit, ObstacleKey};

/// Height of a person when the file does not give one, m.
pub const PERSON_DEFAULT_HEIGHT: f32 = 1.7;

/// Largest magnitude accepted for any number in a map file (m or degrees). Keeps geometry finite
/// in `f32` and catches unit slips such as millimetres.
pub const MAX_MAGNITUDE: f64 = 10_000.0;

impl MapError {
    fn whole_file(file: &Path, kind: MapErrorKind) -> Self {
        MapError { location: Location { file: file.to_path_buf(), line: None, column: None }, kind }
    }
}

impl Map {
    /// Reads and validates a map file.
    pub fn load(path: &Path) -> Result<Map, MapError> {
        let bytes =
            std::fs::read(path).map_err(|e| MapError::whole_file(path, MapErrorKind::Io(e)))?;
        Map::from_bytes(&bytes, path)
    }

    /// Parses and validates a map file's raw bytes; `file` is only used in errors and for the
    /// default map name.
    pub fn from_bytes(bytes: &[u8], file: &Path) -> Result<Map, MapError> {
        match std::str::from_utf8(bytes) {
            Ok(text) => Map::parse(text, file),
            Err(e) => {
                let (line, column) = line_column(bytes, e.valid_up_to());
                Err(MapError {
                    location: Location {
                        file: file.to_path_buf(),
                        line: Some(line),
                        column: Some(column),
                    },
                    kind: MapErrorKind::NotUtf8,
                })
            }
        }
    }

    /// Parses and validates map text; `file` is only used in errors and for the default map name.
    pub fn parse(text: &str, file: &Path) -> Result<Map, MapError> {
        let src = Source { text, file };
        let doc = DeTable::parse(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            src.error(&span, MapErrorKind::Syntax(e.message().to_string()))
        })?;
        let mut doc_spans = DocSpans::default();
        let map = read_map(&src, doc.get_ref(), &mut doc_spans)?;
        if let Err((culprit, kind)) = validate::check(&map) {
            let span = doc_spans.span_of(culprit);
            return Err(src.error(&span, kind));
        }
        Ok(map)
    }

    /// Checks a map built in code against the rules a map file must follow (everything inside the
    /// arena and under the ceiling, unique names, a clear spawn point).
    pub fn validate(&self) -> Result<(), MapErrorKind> {
        validate::check(self).map_err(|(_, kind)| kind)
    }
}

/// 1-based line and column (in characters) of byte `offset`.
fn line_column(bytes: &[u8], offset: usize) -> (u32, u32) {
    let before = &bytes[..offset.min(bytes.len())];
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    // Count characters, not bytes: skip UTF-8 continuation bytes.
    let column = 1 + before[line_start..].iter().filter(|&&b| b & 0xC0 != 0x80).count();
    (saturate(line), saturate(column))
}

fn saturate(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The text being parsed, for turning spans into locations.
struct Source<'a> {
    text: &'a str,
    file: &'a Path,
}

impl Source<'_> {
    fn error(&self, span: &Range<usize>, kind: MapErrorKind) -> MapError {
        let (line, column) = line_column(self.text.as_bytes(), span.start);
        MapError {
            location: Location {
                file: self.file.to_path_buf(),
                line: Some(line),
                column: Some(column),
            },
            kind,
        }
    }

    /// The source text of a value, shortened, for messages.
    fn snippet(&self, span: &Range<usize>) -> String {
        let raw = self.text.get(span.clone()).unwrap_or("?").trim();
        let mut out: String = raw.chars().take(40).collect();
        if raw.chars().count() > 40 {
            out.push('…');
        }
        out
    }
}

/// Spans of what validation can complain about, to point the error at the right line.
#[derive(Default)]
struct DocSpans {
    spawn_position: Range<usize>,
    spawn_altitude: Range<usize>,
    obstacles: Vec<ObstacleSpans>,
}

struct ObstacleSpans {
    header: Range<usize>,
    height: Range<usize>,
    name: Range<usize>,
}

impl DocSpans {
    fn span_of(&self, culprit: Culprit) -> Range<usize> {
        match culprit {
            Culprit::SpawnPosition => self.spawn_position.clone(),
            Culprit::SpawnAltitude => self.spawn_altitude.clone(),
            Culprit::Obstacle { index, key } => match self.obstacles.get(index) {
                Some(spans) => match key {
                    ObstacleKey::Header => spans.header.clone(),
                    ObstacleKey::Height => spans.height.clone(),
                    ObstacleKey::Name => spans.name.clone(),
                },
                None => 0..0,
            },
        }
    }
}

type Value<'i> = Spanned<DeValue<'i>>;

/// One TOML table being read, with what it is called in messages.
struct TableReader<'s, 't, 'i> {
    src: &'s Source<'s>,
    table: &'t DeTable<'i>,
    /// The table's header (or inline `{`), where "missing key" errors point.
    span: Range<usize>,
    what: String,
}

impl<'t, 'i> TableReader<'_, 't, 'i> {
    fn err(&self, span: &Range<usize>, kind: MapErrorKind) -> MapError {
        self.src.error(span, kind)
    }

    /// Rejects keys not in `allowed`, reporting the first in the file.
    fn check_keys(&self, allowed: &'static [&'static str]) -> Result<(), MapError> {
        let unknown = self
            .table
            .iter()
            .map(|(k, _)| k)
            .filter(|k| !allowed.contains(&k.get_ref().as_ref()))
            .min_by_key(|k| k.span().start);
        match unknown {
            Some(key) => Err(self.err(
                &key.span(),
                MapErrorKind::UnknownKey {
                    key: key.get_ref().to_string(),
                    table: self.what.clone(),
                    allowed,
                },
            )),
            None => Ok(()),
        }
    }

    fn get(&self, key: &str) -> Option<&'t Value<'i>> {
        self.table.get(key)
    }

    fn required(&self, key: &str) -> Result<&'t Value<'i>, MapError> {
        self.get(key).ok_or_else(|| {
            self.err(
                &self.span,
                MapErrorKind::MissingKey { key: key.to_string(), table: self.what.clone() },
            )
        })
    }

    fn wrong_type(&self, key: &str, value: &Value<'_>, expected: &'static str) -> MapError {
        let found = format!("{} {}", value.get_ref().type_str(), self.src.snippet(&value.span()));
        self.err(&value.span(), MapErrorKind::WrongType { key: key.to_string(), expected, found })
    }

    fn string(&self, key: &str, value: &'t Value<'i>) -> Result<&'t str, MapError> {
        match value.get_ref() {
            DeValue::String(s) if s.is_empty() => {
                Err(self.err(&value.span(), MapErrorKind::Empty { key: key.to_string() }))
            }
            DeValue::String(s) => Ok(s.as_ref()),
            _ => Err(self.wrong_type(key, value, "a string")),
        }
    }

    fn opt_string(&self, key: &str) -> Result<Option<&'t str>, MapError> {
        self.get(key).map(|v| self.string(key, v)).transpose()
    }

    fn number(&self, key: &str, value: &Value<'_>, rule: Rule) -> Result<f32, MapError> {
        let bad = |problem: &'static str| {
            self.err(
                &value.span(),
                MapErrorKind::BadNumber {
                    key: key.to_string(),
                    value: self.src.snippet(&value.span()),
                    problem,
                },
            )
        };
        let parsed = match value.get_ref() {
            DeValue::Integer(i) => {
                i64::from_str_radix(i.as_str(), i.radix()).ok().map(|i| i as f64)
            }
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            _ => return Err(self.wrong_type(key, value, "a number")),
        };
        let Some(v) = parsed else { return Err(bad("not a number this parser can read")) };
        if v.is_nan() {
            return Err(bad("NaN is not allowed"));
        }
        if v.is_infinite() {
            return Err(bad("must be finite"));
        }
        if v.abs() > MAX_MAGNITUDE {
            return Err(bad("too large (more than 10000)"));
        }
        if rule == Rule::Positive && v <= 0.0 {
            return Err(bad("must be greater than 0"));
        }
        Ok(v as f32)
    }

    fn req_number(&self, key: &str, rule: Rule) -> Result<(f32, Range<usize>), MapError> {
        let value = self.required(key)?;
        Ok((self.number(key, value, rule)?, value.span()))
    }

    fn opt_number(&self, key: &str, rule: Rule) -> Result<Option<(f32, Range<usize>)>, MapError> {
        self.get(key).map(|v| Ok((self.number(key, v, rule)?, v.span()))).transpose()
    }

    /// A two-element array of numbers, `[x, y]`.
    fn pair(&self, key: &str, rule: Rule) -> Result<([f32; 2], Range<usize>), MapError> {
        let value = self.required(key)?;
        let expected = "an array of two numbers, like [1.0, 2.0]";
        let DeValue::Array(items) = value.get_ref() else {
            return Err(self.wrong_type(key, value, expected));
        };
        if items.len() != 2 {
            return Err(self.wrong_type(key, value, expected));
        }
        Ok(([self.number(key, &items[0], rule)?, self.number(key, &items[1], rule)?], value.span()))
    }

    fn sub_table(&self, key: &str, value: &'t Value<'i>) -> Result<&'t DeTable<'i>, MapError> {
        match value.get_ref() {
            DeValue::Table(t) => Ok(t),
            _ => Err(self.wrong_type(key, value, "a table")),
        }
    }
}

/// What a number must satisfy besides being finite.
#[derive(Clone, Copy, PartialEq)]
enum Rule {
    Any,
    Positive,
}

fn read_map(src: &Source<'_>, doc: &DeTable<'_>, spans: &mut DocSpans) -> Result<Map, MapError> {
    let root = TableReader { src, table: doc, span: 0..0, what: "the top level".to_string() };
    root.check_keys(&["name", "arena", "spawn", "obstacle"])?;
    let name = match root.opt_string("name")? {
        Some(name) => name.to_string(),
        None => src.file.file_stem().map_or("map".into(), |s| s.to_string_lossy().into_owned()),
    };

    let missing_table = |key: &str| {
        MapError::whole_file(
            src.file,
            MapErrorKind::MissingKey { key: key.to_string(), table: "the top level".to_string() },
        )
    };
    let arena_value = root.get("arena").ok_or_else(|| missing_table("arena"))?;
    let arena = read_arena(&TableReader {
        src,
        table: root.sub_table("arena", arena_value)?,
        span: arena_value.span(),
        what: "[arena]".to_string(),
    })?;

    let spawn_value = root.get("spawn").ok_or_else(|| missing_table("spawn"))?;
    let spawn = read_spawn(
        &TableReader {
            src,
            table: root.sub_table("spawn", spawn_value)?,
            span: spawn_value.span(),
            what: "[spawn]".to_string(),
        },
        spans,
    )?;

    let mut obstacles = Vec::new();
    if let Some(list) = root.get("obstacle") {
        let expected = "an array of tables ([[obstacle]] sections)";
        let DeValue::Array(items) = list.get_ref() else {
            return Err(root.wrong_type("obstacle", list, expected));
        };
        let mut counters = [0usize; 4];
        for item in items.iter() {
            let DeValue::Table(table) = item.get_ref() else {
                return Err(root.wrong_type("obstacle", item, expected));
            };
            let reader =
                TableReader { src, table, span: item.span(), what: "[[obstacle]]".to_string() };
            let (obstacle, obstacle_spans) = read_obstacle(reader, &arena, &mut counters)?;
            obstacles.push(obstacle);
            spans.obstacles.push(obstacle_spans);
        }
    }
    Ok(Map { name, arena, spawn, obstacles })
}

fn read_arena(t: &TableReader<'_, '_, '_>) -> Result<Arena, MapError> {
    t.check_keys(&["size", "ceiling"])?;
    let ([size_x, size_y], _) = t.pair("size", Rule::Positive)?;
    let (ceiling, _) = t.req_number("ceiling", Rule::Positive)?;
    Ok(Arena { size_x, size_y, ceiling })
}

fn read_spawn(t: &TableReader<'_, '_, '_>, spans: &mut DocSpans) -> Result<Spawn, MapError> {
    t.check_keys(&["position", "altitude", "yaw_deg"])?;
    let (position, position_span) = t.pair("position", Rule::Any)?;
    let (altitude, altitude_span) = t.req_number("altitude", Rule::Positive)?;
    let yaw = t.opt_number("yaw_deg", Rule::Any)?.map(|(deg, _)| deg.to_radians());
    spans.spawn_position = position_span;
    spans.spawn_altitude = altitude_span;
    Ok(Spawn { position, altitude, yaw })
}

/// The obstacle kinds, in the order of the per-kind name counters.
const KINDS: [&str; 4] = ["cylinder", "wall", "pillar", "person"];

fn read_obstacle(
    mut t: TableReader<'_, '_, '_>,
    arena: &Arena,
    counters: &mut [usize; 4],
) -> Result<(Obstacle, ObstacleSpans), MapError> {
    let kind_value = t.required("kind")?;
    let kind = t.string("kind", kind_value)?;
    let Some(kind_index) = KINDS.iter().position(|k| *k == kind) else {
        return Err(t.err(&kind_value.span(), MapErrorKind::UnknownKind(kind.to_string())));
    };
    counters[kind_index] += 1;
    let name = match t.opt_string("name")? {
        Some(name) => name.to_string(),
        None => format!("{kind}-{}", counters[kind_index]),
    };
    t.what = format!("{kind} \"{name}\"");
    t.check_keys(match kind {
        "cylinder" => &["kind", "name", "center", "radius", "height"],
        "wall" => &["kind", "name", "from", "to", "thickness", "height"],
        "pillar" => &["kind", "name", "center", "size", "yaw_deg", "height"],
        _ => &["kind", "name", "position", "height"],
    })?;

    let header = t.span.clone();
    let name_span = t.get("name").map_or(header.clone(), |v| v.span());
    let height = t.opt_number("height", Rule::Positive)?;
    let height_span = height.as_ref().map_or(header.clone(), |(_, span)| span.clone());
    let default_height = if kind == "person" { PERSON_DEFAULT_HEIGHT } else { arena.ceiling };
    let height = height.map_or(default_height, |(h, _)| h);

    let shape = match kind {
        "cylinder" => {
            let (center, _) = t.pair("center", Rule::Any)?;
            let (radius, _) = t.req_number("radius", Rule::Positive)?;
            ObstacleShape::Cylinder { center, radius, height }
        }
        "wall" => {
            let (from, _) = t.pair("from", Rule::Any)?;
            let (to, to_span) = t.pair("to", Rule::Any)?;
            let (thickness, _) = t.req_number("thickness", Rule::Positive)?;
            if from == to {
                return Err(t.err(&to_span, MapErrorKind::ZeroLengthWall { name }));
            }
            ObstacleShape::Wall { from, to, thickness, height }
        }
        "pillar" => {
            let (center, _) = t.pair("center", Rule::Any)?;
            let (size, _) = t.pair("size", Rule::Positive)?;
            let yaw = t.opt_number("yaw_deg", Rule::Any)?.map_or(0.0, |(deg, _)| deg.to_radians());
            ObstacleShape::Pillar { center, size, yaw, height }
        }
        _ => {
            let (position, _) = t.pair("position", Rule::Any)?;
            ObstacleShape::Person { position, height }
        }
    };
    let line = line_column(t.src.text.as_bytes(), header.start).0 as usize;
    Ok((
        Obstacle { name, shape, line },
        ObstacleSpans { header, height: height_span, name: name_span },
    ))
}
