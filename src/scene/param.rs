//! Scene keys by name: [`Param`], the one parsed form of a dotted scene key
//! (`mesh.radius_mm`, `model.cosh.kappa_m`, `model.superquadratic.quartic_nm4[1]`) that
//! [`crate::Scene::set`] and [`crate::Scene::unset`], the axes of a sweep, the parameters of a
//! design and the keys of `[output] sensitivities` share. A key is parsed once, where it is
//! read; what it names in a scene's TOML table (a value, an element of an array) is found
//! by its methods, not by splitting the text again.

use std::fmt;

/// A dotted scene key: the names of the tables it goes through, the name of its value and,
/// for an element of an array (`quartic_nm4[1]`), the element's index.
///
/// ```
/// use braidmesh::Param;
/// let p: Param = "model.superquadratic.quartic_nm4[1]".parse().unwrap();
/// assert_eq!(p.as_str(), "model.superquadratic.quartic_nm4[1]");
/// assert_eq!(p.column(), "dforce_d_model_superquadratic_quartic_nm4_1");
/// assert!("mesh..radius_mm".parse::<Param>().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Param {
    /// The key as written.
    text: String,
    /// The dot-separated names, the value's name last (without its index).
    names: Vec<String>,
    /// The array index of the last name, if the key names an element.
    index: Option<usize>,
}

/// Why a text is not a dotted scene key.
const NOT_A_KEY: &str = "is not a dotted scene key such as `fiber.diameter_mm`";

impl std::str::FromStr for Param {
    type Err = String;

    /// Parse a dotted key: names of letters, digits, `_` and `-` separated by dots, the
    /// last one optionally followed by an array index `[i]`. The error is the reason
    /// (for a message that names the field the key came from).
    fn from_str(text: &str) -> std::result::Result<Param, String> {
        let mut names: Vec<String> = text.split('.').map(str::to_string).collect();
        let mut index = None;
        if let Some(last) = names.last_mut() {
            if let Some(open) = last.find('[') {
                let digits = last[open + 1..]
                    .strip_suffix(']')
                    .filter(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
                    .ok_or_else(|| format!("{NOT_A_KEY}: an index is written `name[0]`"))?;
                index = Some(digits.parse::<usize>().map_err(|e| e.to_string())?);
                last.truncate(open);
            }
        }
        let name_ok = |n: &String| {
            !n.is_empty()
                && n.chars()
                    .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
        };
        if !names.iter().all(name_ok) {
            return Err(NOT_A_KEY.to_string());
        }
        Ok(Param {
            text: text.to_string(),
            names,
            index,
        })
    }
}

impl fmt::Display for Param {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl Param {
    /// The key as written (`mesh.radius_mm`).
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The `path.csv` column of this key as a sensitivity: `dforce_d_<key>` with `.`, `[`
    /// and `]` replaced by `_` (the trailing one dropped), e.g.
    /// `dforce_d_fiber_diameter_mm`, `dforce_d_model_superquadratic_quartic_nm4_0`.
    pub fn column(&self) -> String {
        let mut c = format!("dforce_d_{}", self.names.join("_"));
        if let Some(i) = self.index {
            c.push_str(&format!("_{i}"));
        }
        c
    }

    /// The names before the value's: the tables the key goes through.
    pub(crate) fn tables(&self) -> &[String] {
        &self.names[..self.names.len() - 1]
    }

    /// The value's own name (`radius_mm`; `quartic_nm4` of `quartic_nm4[1]`).
    pub(crate) fn name(&self) -> &str {
        &self.names[self.names.len() - 1]
    }

    /// The array index of an element key (`1` of `quartic_nm4[1]`).
    pub(crate) fn index(&self) -> Option<usize> {
        self.index
    }

    /// The key with its first `n` names, as text (`mesh` of `mesh.radius_mm`).
    fn prefix(&self, n: usize) -> String {
        self.names[..n].join(".")
    }

    /// The value this key names in `table`, if it is there.
    pub(crate) fn get<'a>(&self, table: &'a toml::Table) -> Option<&'a toml::Value> {
        let mut t = table;
        for p in self.tables() {
            t = t.get(p)?.as_table()?;
        }
        let v = t.get(self.name())?;
        match self.index {
            Some(i) => v.as_array()?.get(i),
            None => Some(v),
        }
    }

    /// Set the value this key names in `table` to `value`, creating the tables it goes
    /// through; an element key needs its array to be there, long enough. The error is the
    /// reason (a name on the way is a value, not a table; no such element).
    pub(crate) fn set(
        &self,
        table: &mut toml::Table,
        value: toml::Value,
    ) -> std::result::Result<(), String> {
        let t = self.table_mut(table, true)?;
        match self.index {
            None => {
                t.insert(self.name().to_string(), value);
                Ok(())
            }
            Some(i) => {
                let slot = t
                    .get_mut(self.name())
                    .and_then(|v| v.as_array_mut())
                    .and_then(|a| a.get_mut(i))
                    .ok_or_else(|| self.no_element())?;
                *slot = value;
                Ok(())
            }
        }
    }

    /// Remove the value this key names from `table`, returning it (`None` if it is not
    /// there). An element of an array cannot be removed alone (the array would shift):
    /// that is an error, as is a name on the way that is a value.
    pub(crate) fn remove(
        &self,
        table: &mut toml::Table,
    ) -> std::result::Result<Option<toml::Value>, String> {
        if self.index.is_some() {
            return Err(format!(
                "names one element of `{}`; remove or set the whole array",
                self.prefix(self.names.len())
            ));
        }
        match self.table_mut(table, false) {
            Ok(t) => Ok(t.remove(self.name())),
            Err(e) if e.is_empty() => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// The table holding this key's value; with `create`, missing tables are created, else
    /// a missing table is the empty error (nothing to find).
    fn table_mut<'a>(
        &self,
        table: &'a mut toml::Table,
        create: bool,
    ) -> std::result::Result<&'a mut toml::Table, String> {
        let mut t = table;
        for (i, p) in self.tables().iter().enumerate() {
            if !create && !t.contains_key(p) {
                return Err(String::new());
            }
            let entry = t
                .entry(p.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = entry
                .as_table_mut()
                .ok_or_else(|| format!("`{}` is a value, not a table", self.prefix(i + 1)))?;
        }
        Ok(t)
    }

    fn no_element(&self) -> String {
        format!(
            "`{}` has no element {} (an element key sets one value of an array the scene gives)",
            self.prefix(self.names.len()),
            self.index.unwrap_or(0)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn parses_names_and_an_index_once() {
        let p: Param = "model.superquadratic.quartic_nm4[2]".parse().unwrap();
        assert_eq!(p.tables(), ["model", "superquadratic"]);
        assert_eq!((p.name(), p.index()), ("quartic_nm4", Some(2)));
        assert_eq!(p.to_string(), "model.superquadratic.quartic_nm4[2]");
        let q: Param = "name".parse().unwrap();
        assert!(q.tables().is_empty() && q.index().is_none());
        for bad in [
            "",
            ".",
            "mesh.",
            ".mesh",
            "mesh..radius",
            "a[",
            "a[]",
            "a[x]",
            "a[1]b",
            "a b",
            "a[1].b",
        ] {
            assert!(bad.parse::<Param>().is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn columns_as_path_csv_names_them() {
        let c = |k: &str| k.parse::<Param>().unwrap().column();
        assert_eq!(c("fiber.diameter_mm"), "dforce_d_fiber_diameter_mm");
        assert_eq!(
            c("model.superquadratic.quartic_nm4[0]"),
            "dforce_d_model_superquadratic_quartic_nm4_0"
        );
        assert_eq!(c("model.cosh.kappa_m"), "dforce_d_model_cosh_kappa_m");
    }

    #[test]
    fn gets_sets_and_removes_in_a_table() {
        let mut t = table(
            "[mesh]\nradius_mm = 4.0\n[model.superquadratic]\nquartic_nm4 = [1.0, 2.0, 3.0]\n",
        );
        let r: Param = "mesh.radius_mm".parse().unwrap();
        let q: Param = "model.superquadratic.quartic_nm4[1]".parse().unwrap();
        assert_eq!(r.get(&t), Some(&toml::Value::Float(4.0)));
        assert_eq!(q.get(&t), Some(&toml::Value::Float(2.0)));
        q.set(&mut t, toml::Value::Float(7.0)).unwrap();
        assert_eq!(
            t["model"]["superquadratic"]["quartic_nm4"],
            toml::Value::Array(vec![1.0.into(), 7.0.into(), 3.0.into()])
        );
        let new: Param = "loading.levels".parse().unwrap();
        new.set(&mut t, toml::Value::Integer(3)).unwrap();
        assert_eq!(t["loading"]["levels"], toml::Value::Integer(3));
        assert_eq!(r.remove(&mut t).unwrap(), Some(toml::Value::Float(4.0)));
        assert_eq!(r.remove(&mut t).unwrap(), None);
        let absent: Param = "fiber.diameter_mm".parse().unwrap();
        assert_eq!(absent.remove(&mut t).unwrap(), None);
        assert!(q.remove(&mut t).unwrap_err().contains("whole array"));
        let far: Param = "model.superquadratic.quartic_nm4[3]".parse().unwrap();
        assert!(far
            .set(&mut t, 1.0.into())
            .unwrap_err()
            .contains("no element 3"));
        let through: Param = "loading.levels.x".parse().unwrap();
        let e = through.set(&mut t, 1.0.into()).unwrap_err();
        assert_eq!(e, "`loading.levels` is a value, not a table");
        assert_eq!(through.remove(&mut t).unwrap_err(), e);
    }
}
