//! Each bond's memory, of its law's own type (`BondLaw::Memory`): the bonds
//! hold it as one column the shared state does not look into, so that a new
//! law's memory changes neither the bonds, nor the lanes, nor the restart
//! file's format (a column is written as its law's serde writes a list of
//! its memories; a law without memory, `()`, as an empty list).

use crate::error::{Error, Result};
use serde::{de::DeserializeOwned, Deserialize, Deserializer, Serialize, Serializer};
use std::any::Any;
use std::fmt::Debug;

/// What a law's per-bond memory must be: a plain value, carried from step
/// to step, written to and read from restart files (exact float round
/// trip), and held in the bond loop's lanes as `WORDS` f64 words (at most 4),
/// one array per word, which the vector unit reads whole.
pub trait LawMemory: Copy + Default + PartialEq + Debug + Send + Sync + Serialize + DeserializeOwned + 'static {
    /// How many f64 words it takes in the lanes.
    const WORDS: usize;
    /// Its words, `words[..WORDS]`.
    fn to_words(&self, words: &mut [f64]);
    /// The memory of these words (`words[..WORDS]`).
    fn from_words(words: &[f64]) -> Self;
}

/// No memory: no words.
impl LawMemory for () {
    const WORDS: usize = 0;
    #[inline(always)]
    fn to_words(&self, _: &mut [f64]) {}
    #[inline(always)]
    fn from_words(_: &[f64]) -> Self {}
}

/// A column of memories of one type, type-erased.
trait Column: Send + Sync {
    fn clone_box(&self) -> Box<dyn Column>;
    fn to_json(&self) -> serde_json::Value;
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
    fn permute(&mut self, new_to_old: &[u32], done: &mut [bool]);
}

impl<M: LawMemory> Column for Vec<M> {
    fn clone_box(&self) -> Box<dyn Column> {
        Box::new(self.clone())
    }
    fn to_json(&self) -> serde_json::Value {
        if std::mem::size_of::<M>() == 0 {
            serde_json::Value::Array(Vec::new())
        } else {
            serde_json::to_value(self).expect("a law's memory serialises")
        }
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
    fn permute(&mut self, new_to_old: &[u32], done: &mut [bool]) {
        if std::mem::size_of::<M>() > 0 {
            crate::sim::permute(self, new_to_old, done);
        }
    }
}

/// The memories of every bond, in bond order: bound to a law's memory type
/// (`bind`, by the simulation, which knows its law), or not yet (as the
/// bonds are built, or read from a restart file: the list as read, which
/// `bind` parses).
pub struct BondMemories(Memories);

enum Memories {
    Unbound(serde_json::Value),
    Bound(Box<dyn Column>),
}

impl Default for BondMemories {
    fn default() -> Self {
        BondMemories(Memories::Unbound(serde_json::Value::Array(Vec::new())))
    }
}

impl Clone for BondMemories {
    fn clone(&self) -> Self {
        BondMemories(match &self.0 {
            Memories::Unbound(v) => Memories::Unbound(v.clone()),
            Memories::Bound(c) => Memories::Bound(c.clone_box()),
        })
    }
}

impl Debug for BondMemories {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "BondMemories({})", self.to_json())
    }
}

impl Serialize for BondMemories {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.to_json().serialize(s)
    }
}

impl<'de> Deserialize<'de> for BondMemories {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        Ok(BondMemories(Memories::Unbound(serde_json::Value::deserialize(d)?)))
    }
}

impl BondMemories {
    /// The list as a restart file holds it.
    pub fn to_json(&self) -> serde_json::Value {
        match &self.0 {
            Memories::Unbound(v) => v.clone(),
            Memories::Bound(c) => c.to_json(),
        }
    }

    /// Makes this a column of `n` memories of type `M`: kept if it is one
    /// already; a fresh one (each the law's `Default`, an unloaded bond) if
    /// nothing was given (an empty list); else the list read (a restart
    /// file's) parsed as `n` memories of `M`, refused under the key
    /// `bonds.memory` otherwise.
    pub fn bind<M: LawMemory>(&mut self, n: usize) -> Result<()> {
        let column: Vec<M> = match &self.0 {
            Memories::Bound(c) => match c.as_any().downcast_ref::<Vec<M>>() {
                Some(v) if v.len() == n => return Ok(()),
                _ => vec![M::default(); n], // another law's, or other bonds': the law starts afresh
            },
            Memories::Unbound(serde_json::Value::Array(a)) if a.is_empty() => vec![M::default(); n],
            Memories::Unbound(v) => {
                let column: Vec<M> = serde_json::from_value(v.clone()).map_err(|e| {
                    Error::invalid("bonds.memory", e.to_string(), "the memories of the config's bond law")
                })?;
                if column.len() != n || std::mem::size_of::<M>() == 0 {
                    return Err(Error::invalid(
                        "bonds.memory",
                        format!("{} values", column.len()),
                        format!("one per bond ({n}) for a law with memory, none otherwise"),
                    ));
                }
                column
            }
        };
        self.0 = Memories::Bound(Box::new(column));
        Ok(())
    }

    /// The column, of type `M` (panics unless bound to it by `bind`: the
    /// simulation binds it to its law before anything reads it).
    pub fn of<M: LawMemory>(&self) -> &[M] {
        match &self.0 {
            Memories::Bound(c) => c.as_any().downcast_ref::<Vec<M>>().expect("bond memories of another law"),
            Memories::Unbound(_) => panic!("bond memories read before they were bound to the bond law"),
        }
    }

    /// The column, of type `M`, to write (as `of`).
    pub fn of_mut<M: LawMemory>(&mut self) -> &mut [M] {
        match &mut self.0 {
            Memories::Bound(c) => c.as_any_mut().downcast_mut::<Vec<M>>().expect("bond memories of another law"),
            Memories::Unbound(_) => panic!("bond memories written before they were bound to the bond law"),
        }
    }

    /// Reorders the memories with the bonds: new bond k is old `new_to_old[k]`.
    pub(crate) fn permute(&mut self, new_to_old: &[u32], done: &mut [bool]) {
        if let Memories::Bound(c) = &mut self.0 {
            c.permute(new_to_old, done);
        }
    }
}
