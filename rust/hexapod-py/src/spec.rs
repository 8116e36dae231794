//! The pipeline spec's keywords (`hexapod_core::spec::keywords`) between Python and the core:
//! Python values laid over a spec as a serde overlay, and a spec's keyword values as a dict.
//! Every default stays in the core's structs.

use crate::convert::describe;
use crate::error::IntoPy;
use hexapod_core::spec::{keywords, section_keywords, PipelineSpec, SpecKeyword};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// `base` with the spec keywords in `fields` laid over it (a value of None keeps the field).
/// `sections` limits the keywords to those of some sections (`""` for `use_imu`); an unknown
/// keyword is a `TypeError` listing the allowed ones, a bad value a `ValueError` naming it.
/// The spec is validated as a whole.
pub fn overlay(
    base: &PipelineSpec,
    fields: Option<&Bound<'_, PyDict>>,
    sections: Option<&[&str]>,
) -> PyResult<PipelineSpec> {
    let allowed: Vec<SpecKeyword> = keywords()
        .into_iter()
        .filter(|k| sections.is_none_or(|s| s.contains(&k.section)))
        .collect();
    base.with_keywords(values(fields, &allowed)?).py()
}

/// `base` with the keywords of `sections` in `fields` laid over it, not validated as a
/// whole: the caller checks the part it builds (`Controller` its parameters).
pub fn overlay_sections(
    base: &PipelineSpec,
    fields: Option<&Bound<'_, PyDict>>,
    sections: &[&'static str],
) -> PyResult<PipelineSpec> {
    let allowed = section_keywords(sections);
    base.with_fields(&allowed, values(fields, &allowed)?).py()
}

/// The keyword values of `fields` as TOML, None left out; a keyword not among `allowed` is
/// a `TypeError` listing them.
fn values(
    fields: Option<&Bound<'_, PyDict>>,
    allowed: &[SpecKeyword],
) -> PyResult<Vec<(String, toml::Value)>> {
    let mut out = Vec::new();
    let Some(d) = fields else {
        return Ok(out);
    };
    for (k, v) in d.iter() {
        let name: String = k.extract()?;
        if !allowed.iter().any(|a| a.name == name) {
            let names: Vec<&str> = allowed.iter().map(|a| a.name.as_str()).collect();
            return Err(PyTypeError::new_err(format!(
                "unexpected keyword {name:?}: allowed {}",
                names.join(", ")
            )));
        }
        if !v.is_none() {
            out.push((name.clone(), toml_value(&v, &name)?));
        }
    }
    Ok(out)
}

/// The keyword values of `spec` as a dict (ranges as tuples), in the core's order.
pub fn keyword_dict<'py>(py: Python<'py>, spec: &PipelineSpec) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for (name, v) in spec.keyword_values().py()? {
        out.set_item(name, py_value(py, &v)?)?;
    }
    Ok(out)
}

/// A Python value as a TOML value: bool, int, float, str, and lists, tuples and dicts of
/// them, for the keyword `name`. The field's type is checked by the core's parser, so that
/// a number given as a string is refused there, naming the field.
pub fn toml_value(value: &Bound<'_, PyAny>, name: &str) -> PyResult<toml::Value> {
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.cast::<PyInt>().is_ok() {
        return match value.extract::<i64>() {
            Ok(i) => Ok(toml::Value::Integer(i)),
            Err(_) => Err(PyValueError::new_err(format!(
                "{name} = {} is out of range of a 64-bit integer",
                describe(value)
            ))),
        };
    }
    if let Ok(f) = value.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let path = format!("{name}.{key}");
            t.insert(key, toml_value(&v, &path)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if value.cast::<PyList>().is_ok() || value.cast::<PyTuple>().is_ok() {
        let mut items = Vec::new();
        for (i, v) in value.try_iter()?.enumerate() {
            items.push(toml_value(&v?, &format!("{name}[{i}]"))?);
        }
        return Ok(toml::Value::Array(items));
    }
    // NumPy scalars and other numbers: an integer (one with `__index__`, `numpy.int64`)
    // stays an integer, so that an integer field takes it; anything else numeric is a float.
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(PyValueError::new_err(format!(
        "{name} = {}: expected a number, a bool, a string, or a list or dict of them",
        describe(value)
    )))
}

/// A TOML value as a Python value (arrays as tuples).
pub fn py_value<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(f) => f.into_pyobject(py)?.into_any(),
        toml::Value::String(s) => s.into_pyobject(py)?.into_any(),
        toml::Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| py_value(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyTuple::new(py, items)?.into_any()
        }
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, py_value(py, x)?)?;
            }
            d.into_any()
        }
        toml::Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
    })
}
