//! Parameters on the DDS node: resolved from the command line, declared on the
//! ros2-client node, validated on every set by the node's own typed parser.
//!
//! A node describes its parameters once, as a parser
//! `fn(&ParamSet) -> Result<P, ParamError>` (the `from_params` of its typed params
//! struct). The host:
//! 1. resolves the node's [`ParamSet`] from the `--params-file` files (sections
//!    matching the node's fully qualified name, in order) and the `-p` overrides;
//! 2. parses it once: a missing, mistyped or out-of-range value stops the node with
//!    an error naming the file, the key and what was expected;
//! 3. declares on the ros2-client node exactly the keys that parse read
//!    ([`ParamSet::read_keys`]), so `ros2 param list/get` show them. An integer
//!    value (`speed_m_s: 19`) is declared as a double when the parser also accepts a
//!    double there, so a later `ros2 param set … 19.5` is not a type change;
//! 4. installs a validator that re-runs the same parser on the current values with
//!    the new one in place, so a set that the node would reject at startup is rejected
//!    over the parameter services too, with the parser's message as the reason;
//! 5. publishes every accepted change as a new typed `P` (see `RosNode::params_watch`).
//!
//! Errors at startup also catch typos: a `-p` for a key the parser never reads, or
//! such a key in a file section written for exactly this node (`/uav1/arbiter:`),
//! is an error. Keys in wildcard sections (`/**:`) that this node does not read are
//! ignored, since they are meant for other nodes (`hcas launch` checks those against
//! every node with `ParamFile::check_known`).
//!
//! Limits (ros2-client's): a parameter may not change type (an integer sent for a
//! double is rejected, as in rclcpp), none can be deleted, there are no descriptors
//! (`describe` has no description or ranges), and `set_parameters_atomically`
//! validates each parameter against the current values alone, not the whole batch.
//! `use_sim_time` is ros2-client's built-in boolean; it is declared `true` unless the
//! files or `-p` say otherwise.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hcas_core::params::{ParamError, ParamErrorKind, ParamFile, ParamSet, ParamValue};
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{
    parameters::raw, Client, Context, Name, Node, ParameterValue, ServiceMapping, ServiceTypeName,
};
use tokio::sync::watch;

use crate::args::RosArgs;
use crate::topic::reliable;
use crate::RosError;

/// The typed parser of a node's parameters (its params struct's `from_params`).
pub type ParamParser<P> = fn(&ParamSet) -> Result<P, ParamError>;

/// The built-in parameter every node has.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// How often [`ParamClient::wait_for_service`] makes its waiters afresh.
pub const SERVICE_RECHECK: Duration = Duration::from_secs(1);

/// A parameter value as ros2-client types it.
pub fn to_ros_value(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(d) => ParameterValue::Double(*d),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::BoolArray(a) => ParameterValue::BooleanArray(a.clone()),
        ParamValue::IntegerArray(a) => ParameterValue::IntegerArray(a.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
        ParamValue::StringArray(a) => ParameterValue::StringArray(a.clone()),
    }
}

/// A ros2-client parameter value as hcas types it. `NOT_SET` (a deletion) and byte
/// arrays have no hcas counterpart and are refused.
pub fn from_ros_value(v: &ParameterValue) -> Result<ParamValue, String> {
    Ok(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(d) => ParamValue::Double(*d),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::BooleanArray(a) => ParamValue::BoolArray(a.clone()),
        ParameterValue::IntegerArray(a) => ParamValue::IntegerArray(a.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        ParameterValue::StringArray(a) => ParamValue::StringArray(a.clone()),
        ParameterValue::NotSet => return Err("hcas parameters cannot be deleted (NOT_SET)".into()),
        ParameterValue::ByteArray(_) => {
            return Err("byte arrays are not hcas parameter values".into())
        }
    })
}

/// Parses `values` as the parameters of node `fqn`; `changed` (if any) is the key
/// whose value came from a parameter service call, for the error message.
fn parse_map<P>(
    parse: ParamParser<P>,
    fqn: &str,
    values: &BTreeMap<String, ParamValue>,
    changed: Option<&str>,
) -> Result<(P, BTreeSet<String>), ParamError> {
    let mut set = ParamSet::resolve(&[], fqn);
    for (k, v) in values {
        let origin = if Some(k.as_str()) == changed {
            "set_parameters"
        } else {
            "current value"
        };
        set.set(k, v.clone(), origin);
    }
    let p = parse(&set)?;
    Ok((p, set.read_keys()))
}

/// What startup resolution produced.
#[derive(Debug)]
pub(crate) struct Resolved<P> {
    pub(crate) params: P,
    /// The values to declare (the keys the parser read), typed for declaration.
    pub(crate) declared: BTreeMap<String, ParamValue>,
    pub(crate) use_sim_time: bool,
}

/// Resolves, parses and checks the parameters of node `node` (fully qualified `fqn`).
pub(crate) fn resolve<P>(
    parse: ParamParser<P>,
    args: &RosArgs,
    node: &str,
    fqn: &str,
    use_sim_time_default: bool,
) -> Result<Resolved<P>, RosError> {
    let files = args
        .params_files
        .iter()
        .map(|f| ParamFile::load(f))
        .collect::<Result<Vec<_>, _>>()?;
    let mut set = ParamSet::resolve(&files, fqn);
    for o in args.params_for(node) {
        set.set(&o.name, o.value.clone(), "-p");
    }
    let params = parse(&set)?;
    let read = set.read_keys();
    let values: BTreeMap<String, ParamValue> =
        set.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    let known = || read.iter().cloned().collect::<Vec<_>>().join(", ");

    let use_sim_time = match values.get(USE_SIM_TIME) {
        None => use_sim_time_default,
        Some(ParamValue::Bool(b)) => *b,
        Some(other) => {
            return Err(ParamError::from(ParamErrorKind::WrongType {
                origin: "parameters".into(),
                node: fqn.into(),
                key: USE_SIM_TIME.into(),
                found: format!("{} {other}", other.type_name()),
                expected: "a bool".into(),
            })
            .into())
        }
    };
    for o in args.params_for(node) {
        if o.name != USE_SIM_TIME && !read.contains(&o.name) {
            return Err(RosError::UnknownParameter {
                node: fqn.into(),
                key: o.name.clone(),
                value: o.value.to_string(),
                known: known(),
            });
        }
    }
    for file in &files {
        for section in file.sections.iter().filter(|s| s.pattern == fqn) {
            if let Some(key) = section
                .values
                .keys()
                .find(|k| *k != USE_SIM_TIME && !read.contains(*k))
            {
                return Err(RosError::UnknownFileParameter {
                    file: file.origin.clone(),
                    section: section.pattern.clone(),
                    node: fqn.into(),
                    key: key.clone(),
                    known: known(),
                });
            }
        }
    }

    let mut declared: BTreeMap<String, ParamValue> = values
        .iter()
        .filter(|(k, _)| read.contains(*k) && *k != USE_SIM_TIME)
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    // Declare an integer as a double where the parser accepts a double there.
    let widen: Vec<(String, ParamValue)> = declared
        .iter()
        .filter_map(|(k, v)| match v {
            ParamValue::Integer(i) => Some((k.clone(), ParamValue::Double(*i as f64))),
            ParamValue::IntegerArray(a) => Some((
                k.clone(),
                ParamValue::DoubleArray(a.iter().map(|i| *i as f64).collect()),
            )),
            _ => None,
        })
        .collect();
    for (k, wide) in widen {
        let mut candidate = declared.clone();
        candidate.insert(k.clone(), wide.clone());
        if parse_map(parse, fqn, &candidate, None).is_ok() {
            declared = candidate;
        }
    }
    Ok(Resolved {
        params,
        declared,
        use_sim_time,
    })
}

/// The node's parameter state shared with ros2-client's validator and set action.
pub(crate) struct ParamBridge<P> {
    fqn: String,
    parse: ParamParser<P>,
    current: Mutex<BTreeMap<String, ParamValue>>,
    tx: watch::Sender<Arc<P>>,
}

impl<P: Send + Sync + 'static> ParamBridge<P> {
    pub(crate) fn new(
        fqn: String,
        parse: ParamParser<P>,
        declared: BTreeMap<String, ParamValue>,
        params: P,
    ) -> Arc<Self> {
        let (tx, _) = watch::channel(Arc::new(params));
        Arc::new(ParamBridge {
            fqn,
            parse,
            current: Mutex::new(declared),
            tx,
        })
    }

    pub(crate) fn subscribe(&self) -> watch::Receiver<Arc<P>> {
        self.tx.subscribe()
    }

    pub(crate) fn current(&self) -> Arc<P> {
        self.tx.borrow().clone()
    }

    pub(crate) fn value(&self, name: &str) -> Option<ParamValue> {
        self.current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(name)
            .cloned()
    }

    fn candidate(
        &self,
        name: &str,
        value: &ParameterValue,
    ) -> Result<BTreeMap<String, ParamValue>, String> {
        let v = from_ros_value(value)
            .map_err(|e| format!("parameter '{name}' (node {}): {e}", self.fqn))?;
        let mut values = self
            .current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        values.insert(name.to_string(), v);
        Ok(values)
    }

    /// ros2-client's validator: the typed parser must accept the set with `value`.
    pub(crate) fn validate(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        if name == USE_SIM_TIME {
            return Ok(());
        }
        let values = self.candidate(name, value)?;
        parse_map(self.parse, &self.fqn, &values, Some(name))
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// ros2-client's set action: record the value and publish the new typed params.
    pub(crate) fn apply(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        if name == USE_SIM_TIME {
            return Ok(());
        }
        let values = self.candidate(name, value)?;
        let parsed = parse_map(self.parse, &self.fqn, &values, Some(name));
        *self.current.lock().unwrap_or_else(|e| e.into_inner()) = values;
        match parsed {
            Ok((p, _)) => {
                self.tx.send_replace(Arc::new(p));
            }
            // Only reachable through set_parameters_atomically (see the module docs):
            // the values are stored, the typed params keep their last valid state.
            Err(e) => tracing::warn!(
                "{}: parameters are inconsistent after an atomic set: {e}",
                self.fqn
            ),
        }
        Ok(())
    }
}

/// A client of another node's parameter services (what `ros2 param` does): list, get
/// and set. Made by `RosNode::parameter_client`.
pub struct ParamClient {
    list: Client<ListParametersRequest, ListParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
    set: Client<SetParametersRequest, SetParametersResponse>,
    target: String,
    timeout: Duration,
    _context: Context,
}

impl ParamClient {
    pub(crate) fn new(node: &mut Node, context: Context, target: &str) -> Result<Self, RosError> {
        let qos = reliable(10);
        let service = |what: &str| {
            let full = format!("{target}/{what}");
            Name::parse(&full).map_err(|e| {
                RosError::dds(format!("parameter service name {full}"), format!("{e:?}"))
            })
        };
        macro_rules! client {
            ($what:literal, $ty:literal) => {
                node.create_client(
                    ServiceMapping::Enhanced,
                    &service($what)?,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| RosError::dds(format!("create client {target}/{}", $what), e))?
            };
        }
        Ok(ParamClient {
            list: client!("list_parameters", "ListParameters"),
            get: client!("get_parameters", "GetParameters"),
            set: client!("set_parameters", "SetParameters"),
            target: target.to_string(),
            timeout: Duration::from_secs(5),
            _context: context,
        })
    }

    /// The fully qualified name of the node this client talks to.
    pub fn target(&self) -> &str {
        &self.target
    }

    /// Sets how long each call waits for its response (default 5 s).
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// Waits until the target's list, get and set services are matched. Needs the
    /// `node` that created this client (its Spinner reports the matches).
    ///
    /// ros2-client's waiter reads the match state when it is made and then only on a
    /// graph event, from a channel 8 deep that drops events while full (as when a
    /// fleet discovers itself, see [`crate::until_matched`]): one whose event was
    /// dropped sleeps through the match. So the waiters are made afresh every
    /// [`SERVICE_RECHECK`]; a match costs at most that much more.
    pub async fn wait_for_service(&self, node: &Node) {
        loop {
            let all = async {
                futures::join!(
                    self.list.wait_for_service(node),
                    self.get.wait_for_service(node),
                    self.set.wait_for_service(node)
                )
            };
            if tokio::time::timeout(SERVICE_RECHECK, all).await.is_ok() {
                return;
            }
        }
    }

    async fn call<Req: ros2_client::Message + 'static, Resp: ros2_client::Message + 'static>(
        &self,
        client: &Client<Req, Resp>,
        what: &str,
        req: Req,
    ) -> Result<Resp, RosError> {
        let what = format!("{what} on {}", self.target);
        match tokio::time::timeout(self.timeout, client.async_call_service(req)).await {
            Ok(r) => r.map_err(|e| RosError::io(&what, format!("{e:?}"))),
            Err(_) => Err(RosError::io(
                &what,
                format!("no response within {:?}", self.timeout),
            )),
        }
    }

    /// Every parameter name of the target (all depths).
    pub async fn list(&self) -> Result<Vec<String>, RosError> {
        let resp = self
            .call(
                &self.list,
                "list_parameters",
                ListParametersRequest {
                    prefixes: vec![],
                    depth: 0,
                },
            )
            .await?;
        Ok(resp.result.names)
    }

    /// The values of `names`, `ParameterValue::NotSet` for names the target lacks.
    pub async fn get(&self, names: &[&str]) -> Result<Vec<ParameterValue>, RosError> {
        let req = GetParametersRequest {
            names: names.iter().map(|n| n.to_string()).collect(),
        };
        let resp = self.call(&self.get, "get_parameters", req).await?;
        Ok(resp.values.into_iter().map(ParameterValue::from).collect())
    }

    /// Sets one parameter. The outer error is a failed call; the inner one is the
    /// target's refusal with its reason.
    pub async fn set(
        &self,
        name: &str,
        value: ParameterValue,
    ) -> Result<Result<(), String>, RosError> {
        let req = SetParametersRequest {
            parameter: vec![raw::Parameter {
                name: name.to_string(),
                value: value.into(),
            }],
        };
        let resp = self.call(&self.set, "set_parameters", req).await?;
        let r = resp
            .results
            .into_iter()
            .next()
            .ok_or_else(|| RosError::io("set_parameters", "empty response"))?;
        Ok(if r.successful { Ok(()) } else { Err(r.reason) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::args::parse_ros_args;

    #[derive(Debug)]
    struct P {
        speed: f64,
        count: i64,
        mode: &'static str,
    }

    fn parse(p: &ParamSet) -> Result<P, ParamError> {
        let speed = p.positive("uav.speed_m_s", "m/s")?;
        let count = p.i64_where("count", "an integer ≥ 1", |c| c >= 1)?;
        let mode = p.choice("mode", &["a", "b"])?;
        if mode == "b" && count > 3 {
            return Err(p.invalid_relation("count", "at most 3 in mode b"));
        }
        Ok(P { speed, count, mode })
    }

    fn dir() -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("hcas_ros_params_{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn file(name: &str, text: &str) -> String {
        let path = dir().join(name);
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    }

    const FILE: &str = "/**:\n  ros__parameters:\n    uav:\n      speed_m_s: 19\n    count: 2\n    mode: a\n    other_node_key: 1\n";

    #[test]
    fn resolves_declares_read_keys_and_widens_doubles() {
        let f = file("ok.yaml", FILE);
        let args = parse_ros_args(&["--ros-args", "--params-file", &f, "-p", "count:=3"]).unwrap();
        let r = resolve(parse, &args, "n", "/uav1/n", true).unwrap();
        assert_eq!(
            (r.params.speed, r.params.count, r.params.mode),
            (19.0, 3, "a")
        );
        assert!(r.use_sim_time);
        let keys: Vec<&str> = r.declared.keys().map(String::as_str).collect();
        assert_eq!(keys, ["count", "mode", "uav.speed_m_s"]);
        assert_eq!(r.declared["uav.speed_m_s"], ParamValue::Double(19.0));
        assert_eq!(r.declared["count"], ParamValue::Integer(3));
    }

    #[test]
    fn startup_errors_name_the_key() {
        let f = file("ok2.yaml", FILE);
        let args = parse_ros_args(&["--ros-args", "--params-file", &f, "-p", "cuont:=3"]).unwrap();
        let e = resolve(parse, &args, "n", "/uav1/n", true)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cuont") && e.contains("/uav1/n") && e.contains("count"),
            "{e}"
        );

        let args = parse_ros_args(&[
            "--ros-args",
            "--params-file",
            &f,
            "-p",
            "uav.speed_m_s:=fast",
        ])
        .unwrap();
        let e = resolve(parse, &args, "n", "/uav1/n", true)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("uav.speed_m_s") && e.contains("a double > 0"),
            "{e}"
        );

        let g = file(
            "typo.yaml",
            &format!("{FILE}/uav1/n:\n  ros__parameters:\n    mdoe: b\n"),
        );
        let args = parse_ros_args(&["--ros-args", "--params-file", &g]).unwrap();
        let e = resolve(parse, &args, "n", "/uav1/n", true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("typo.yaml") && e.contains("mdoe"), "{e}");

        let args =
            parse_ros_args(&["--ros-args", "--params-file", &f, "-p", "use_sim_time:=1"]).unwrap();
        let e = resolve(parse, &args, "n", "/uav1/n", true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("use_sim_time") && e.contains("a bool"), "{e}");
        let args = parse_ros_args(&[
            "--ros-args",
            "--params-file",
            &f,
            "-p",
            "use_sim_time:=false",
        ])
        .unwrap();
        assert!(
            !resolve(parse, &args, "n", "/uav1/n", true)
                .unwrap()
                .use_sim_time
        );
    }

    #[test]
    fn bridge_revalidates_through_the_parser() {
        let f = file("ok3.yaml", FILE);
        let args = parse_ros_args(&["--ros-args", "--params-file", &f]).unwrap();
        let r = resolve(parse, &args, "n", "/uav1/n", true).unwrap();
        let b = ParamBridge::new("/uav1/n".into(), parse, r.declared, r.params);
        let mut rx = b.subscribe();
        assert!(b
            .validate("uav.speed_m_s", &ParameterValue::Double(20.0))
            .is_ok());
        let e = b
            .validate("uav.speed_m_s", &ParameterValue::Double(-1.0))
            .unwrap_err();
        assert!(
            e.contains("set_parameters") && e.contains("uav.speed_m_s") && e.contains("> 0"),
            "{e}"
        );
        // A relation across keys: count 2 is fine in mode b, 4 is not.
        assert!(b
            .validate("mode", &ParameterValue::String("b".into()))
            .is_ok());
        b.apply("mode", &ParameterValue::String("b".into()))
            .unwrap();
        assert!(rx.has_changed().unwrap());
        assert_eq!(rx.borrow_and_update().mode, "b");
        let e = b
            .validate("count", &ParameterValue::Integer(4))
            .unwrap_err();
        assert!(e.contains("at most 3 in mode b"), "{e}");
        assert!(b
            .validate("count", &ParameterValue::NotSet)
            .unwrap_err()
            .contains("deleted"));
        assert!(b
            .validate(USE_SIM_TIME, &ParameterValue::Boolean(false))
            .is_ok());
        assert_eq!(b.value("mode"), Some(ParamValue::String("b".into())));
        assert_eq!(b.current().count, 2);
    }

    #[test]
    fn values_convert_both_ways() {
        for v in [
            ParamValue::Bool(true),
            ParamValue::Integer(-3),
            ParamValue::Double(0.5),
            ParamValue::String("x".into()),
            ParamValue::BoolArray(vec![true]),
            ParamValue::IntegerArray(vec![1, 2]),
            ParamValue::DoubleArray(vec![1.5]),
            ParamValue::StringArray(vec!["a".into()]),
        ] {
            assert_eq!(from_ros_value(&to_ros_value(&v)).unwrap(), v);
        }
        assert!(from_ros_value(&ParameterValue::ByteArray(vec![1])).is_err());
    }
}
