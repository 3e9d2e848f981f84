//! A client of another node's six standard parameter services (`list_parameters`, `get_parameters`,
//! `set_parameters`, `describe_parameters`, ...), for tools (`tendon param`) and tests.
//!
//! The services use the "Enhanced" service mapping, which is what Fast DDS (rclpy's default rmw) and
//! ros2-client's own parameter servers speak (NOTES pitfall 6). A fresh client that calls right after
//! its endpoints matched sometimes lost the first request (NOTES pitfall 4), so every call waits for
//! the match, lets 100 ms pass, and resends once if the first attempt gets no answer.

use std::{
    future::Future,
    time::{Duration, Instant},
};

use futures::{channel::oneshot, future::Either, FutureExt};
pub use ros2_client::ParameterValue;
use ros2_client::{
    parameters::raw,
    qos::History,
    rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
        ListParametersResponse, SetParametersRequest, SetParametersResponse,
    },
    service::Client,
    Message, Name, Node, Parameter, QosProfile, ServiceMapping, ServiceTypeName,
};

use crate::{NodeParams, Runtime};

/// What can go wrong talking to a node's parameter services.
#[derive(Debug, thiserror::Error)]
pub enum ParamClientError {
    #[error("'{0}' is not a fully qualified node name (/namespace/name)")]
    BadNodeName(String),
    #[error("node {node}: no {service} service found within {waited_s:.1} s (is the node running?)")]
    NoService { node: String, service: &'static str, waited_s: f64 },
    #[error("node {node}: {service} gave no answer within {waited_s:.1} s")]
    Timeout { node: String, service: &'static str, waited_s: f64 },
    #[error("node {node}: {service}: {reason}")]
    Dds { node: String, service: &'static str, reason: String },
    #[error("node {node}: {service} answered {got} values for {asked} names")]
    BadAnswer { node: String, service: &'static str, asked: usize, got: usize },
}

/// The outcome of one `set_parameters` entry, as `rcl_interfaces/msg/SetParametersResult`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SetOutcome {
    pub successful: bool,
    pub reason: String,
}

/// One parameter's description (`rcl_interfaces/msg/ParameterDescriptor`, the fields tools show).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDescription {
    pub name: String,
    /// `rcl_interfaces/msg/ParameterType` code (1 bool … 9 string array).
    pub type_code: u8,
    pub description: String,
    pub read_only: bool,
    pub additional_constraints: String,
    /// `floating_point_range`: from, to, step.
    pub floating_point_range: Option<(f64, f64, f64)>,
    /// `integer_range`: from, to, step.
    pub integer_range: Option<(i64, i64, i64)>,
}

impl ParamDescription {
    /// What a Tendon node's `describe_parameters` answers for `d` (the same [`params::descriptor`]).
    pub fn from_decl(d: &crate::params::ParamDecl) -> Self {
        from_raw(raw::ParameterDescriptor::from(crate::params::descriptor(d)))
    }

    /// As `ros2 param describe` prints it.
    pub fn text(&self) -> String {
        let mut s = format!("Parameter name: {}\n  Type: {}\n", self.name, type_code_name(self.type_code));
        if !self.description.is_empty() {
            s.push_str(&format!("  Description: {}\n", self.description));
        }
        let mut c = Vec::new();
        if self.read_only {
            c.push("Read only: true".to_string());
        }
        if let Some((from, to, step)) = self.floating_point_range {
            c.push(format!("Min value: {from:?}"));
            c.push(format!("Max value: {to:?}"));
            if step != 0.0 {
                c.push(format!("Step: {step:?}"));
            }
        }
        if let Some((from, to, step)) = self.integer_range {
            c.push(format!("Min value: {from}"));
            c.push(format!("Max value: {to}"));
            if step != 0 {
                c.push(format!("Step: {step}"));
            }
        }
        if !self.additional_constraints.is_empty() {
            c.push(format!("Additional constraints: {}", self.additional_constraints));
        }
        if !c.is_empty() {
            s.push_str("  Constraints:\n");
            for line in c {
                s.push_str(&format!("    {line}\n"));
            }
        }
        s
    }
}

fn from_raw(d: raw::ParameterDescriptor) -> ParamDescription {
    ParamDescription {
        name: d.name,
        type_code: d.r#type,
        description: d.description,
        read_only: d.read_only,
        additional_constraints: d.additional_constraints,
        floating_point_range: d.floating_point_range.first().map(|r| (r.from_value, r.to_value, r.step)),
        integer_range: d.integer_range.first().map(|r| (r.from_value, r.to_value, r.step)),
    }
}

/// Name of a `ParameterType` code, as `ros2 param describe` prints it.
pub fn type_code_name(code: u8) -> &'static str {
    match code {
        1 => "boolean",
        2 => "integer",
        3 => "double",
        4 => "string",
        5 => "byte array",
        6 => "boolean array",
        7 => "integer array",
        8 => "double array",
        9 => "string array",
        _ => "not set",
    }
}

/// Clients for one target node's parameter services.
pub struct ParamClient {
    node: String,
    list: Client<ListParametersRequest, ListParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
    set: Client<SetParametersRequest, SetParametersResponse>,
    describe: Client<DescribeParametersRequest, DescribeParametersResponse>,
}

impl std::fmt::Debug for ParamClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ParamClient({})", self.node)
    }
}

/// Runs `f` on this thread until it finishes or `timeout` passes (a timer thread fires a oneshot;
/// ros2-client's futures need no particular executor, its Spinner thread delivers the events). The
/// timer thread ends as soon as `f` does (its `done` channel is dropped).
fn block_on_timeout<F: Future>(f: F, timeout: Duration) -> Option<F::Output> {
    let (fire, fired) = oneshot::channel::<()>();
    let (done, done_rx) = std::sync::mpsc::channel::<()>();
    std::thread::spawn(move || {
        if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = done_rx.recv_timeout(timeout) {
            let _ = fire.send(());
        }
    });
    let out = match futures::executor::block_on(futures::future::select(Box::pin(f), fired.fuse())) {
        Either::Left((out, _)) => Some(out),
        Either::Right(_) => None,
    };
    drop(done);
    out
}

fn service_qos() -> QosProfile {
    // What ros2-client's parameter servers use (reliable, volatile, keep-last 1); rclpy's service
    // default is reliable, volatile, keep-last 10 — compatible either way.
    QosProfile::publisher_default().history(History::KeepLast { depth: 1 })
}

fn make_client<Req: Message + Clone + 'static, Resp: Message + Clone + 'static>(
    node: &mut Node,
    target: &str,
    service: &'static str,
    type_name: &str,
) -> Result<Client<Req, Resp>, ParamClientError> {
    let name = Name::new(target, service).map_err(|_| ParamClientError::BadNodeName(target.to_string()))?;
    node.create_client::<Req, Resp>(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("rcl_interfaces", type_name),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| ParamClientError::Dds { node: target.to_string(), service, reason: format!("{e:?}") })
}

/// `/ns/name` with a leading slash, no trailing one.
fn normalize(target: &str) -> Result<String, ParamClientError> {
    let t = if target.starts_with('/') { target.to_string() } else { format!("/{target}") };
    let t = t.trim_end_matches('/').to_string();
    let ok = t.len() > 1
        && t[1..].split('/').all(|tok| {
            let mut c = tok.chars();
            matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_') && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
        });
    if ok {
        Ok(t)
    } else {
        Err(ParamClientError::BadNodeName(target.to_string()))
    }
}

impl ParamClient {
    /// Creates the clients for `target` (`/sea/sea_controller`) on `rt`'s node.
    pub fn new<P: NodeParams>(rt: &mut Runtime<P>, target: &str) -> Result<Self, ParamClientError> {
        let target = normalize(target)?;
        let node = rt.ros_node();
        Ok(ParamClient {
            list: make_client(node, &target, "list_parameters", "ListParameters")?,
            get: make_client(node, &target, "get_parameters", "GetParameters")?,
            set: make_client(node, &target, "set_parameters", "SetParameters")?,
            describe: make_client(node, &target, "describe_parameters", "DescribeParameters")?,
            node: target,
        })
    }

    /// The target node's fully qualified name.
    pub fn target(&self) -> &str {
        &self.node
    }

    fn call<Req: Message + Clone + 'static, Resp: Message + Clone + 'static, P: NodeParams>(
        &self,
        rt: &mut Runtime<P>,
        client: &Client<Req, Resp>,
        service: &'static str,
        req: Req,
        timeout: Duration,
    ) -> Result<Resp, ParamClientError> {
        let start = Instant::now();
        let node: &Node = rt.ros_node();
        if block_on_timeout(client.wait_for_service(node), timeout).is_none() {
            return Err(ParamClientError::NoService { node: self.node.clone(), service, waited_s: timeout.as_secs_f64() });
        }
        std::thread::sleep(Duration::from_millis(100)); // NOTES pitfall 4
        let left = || timeout.saturating_sub(start.elapsed());
        let dds = |e: String| ParamClientError::Dds { node: self.node.clone(), service, reason: e };
        // Two attempts, the first with half of what is left.
        for attempt in 0..2 {
            let budget = if attempt == 0 { left() / 2 } else { left() };
            let id = futures::executor::block_on(client.async_send_request(req.clone())).map_err(|e| dds(format!("{e:?}")))?;
            match block_on_timeout(client.async_receive_response(id), budget) {
                Some(Ok(r)) => return Ok(r),
                Some(Err(e)) => return Err(dds(format!("{e:?}"))),
                None => {}
            }
        }
        Err(ParamClientError::Timeout { node: self.node.clone(), service, waited_s: start.elapsed().as_secs_f64() })
    }

    /// All parameter names (recursive, like `ros2 param list`), sorted.
    pub fn list<P: NodeParams>(&self, rt: &mut Runtime<P>, timeout: Duration) -> Result<Vec<String>, ParamClientError> {
        let req = ListParametersRequest { prefixes: vec![], depth: 0 };
        let mut names = self.call(rt, &self.list, "list_parameters", req, timeout)?.result.names;
        names.sort();
        Ok(names)
    }

    /// Values of `names`, in order (`NotSet` for an unknown name, as the service answers).
    pub fn get<P: NodeParams>(
        &self,
        rt: &mut Runtime<P>,
        names: &[String],
        timeout: Duration,
    ) -> Result<Vec<ParameterValue>, ParamClientError> {
        let req = GetParametersRequest { names: names.to_vec() };
        let values = self.call(rt, &self.get, "get_parameters", req, timeout)?.values;
        if values.len() != names.len() {
            return Err(ParamClientError::BadAnswer {
                node: self.node.clone(),
                service: "get_parameters",
                asked: names.len(),
                got: values.len(),
            });
        }
        Ok(values.into_iter().map(ParameterValue::from).collect())
    }

    /// Sets one parameter; the node's answer says whether it took it and why not.
    pub fn set<P: NodeParams>(
        &self,
        rt: &mut Runtime<P>,
        name: &str,
        value: ParameterValue,
        timeout: Duration,
    ) -> Result<SetOutcome, ParamClientError> {
        let req = SetParametersRequest { parameter: vec![raw::Parameter::from(Parameter { name: name.to_string(), value })] };
        let results = self.call(rt, &self.set, "set_parameters", req, timeout)?.results;
        let r = results.into_iter().next().ok_or(ParamClientError::BadAnswer {
            node: self.node.clone(),
            service: "set_parameters",
            asked: 1,
            got: 0,
        })?;
        Ok(SetOutcome { successful: r.successful, reason: r.reason })
    }

    /// Descriptions of `names`.
    pub fn describe<P: NodeParams>(
        &self,
        rt: &mut Runtime<P>,
        names: &[String],
        timeout: Duration,
    ) -> Result<Vec<ParamDescription>, ParamClientError> {
        let req = DescribeParametersRequest { names: names.to_vec() };
        let values = self.call(rt, &self.describe, "describe_parameters", req, timeout)?.values;
        if values.len() != names.len() {
            return Err(ParamClientError::BadAnswer {
                node: self.node.clone(),
                service: "describe_parameters",
                asked: names.len(),
                got: values.len(),
            });
        }
        Ok(values.into_iter().map(from_raw).collect())
    }
}

/// Parses a value the way `ros2 param set` does: YAML (`1` integer, `1.0` double, `true`, `[1.0, 2.0]`,
/// anything else a string).
pub fn parse_value(text: &str) -> Result<ParameterValue, String> {
    let y: serde_yaml_ng::Value = serde_yaml_ng::from_str(text).map_err(|e| format!("'{text}' is not valid YAML: {e}"))?;
    let j = crate::params::yaml_to_json(&y)?;
    crate::params::from_json(&j).ok_or_else(|| format!("'{text}' is not a parameter value (scalar or list of one type)"))
}

/// A value as `ros2 param get` prints it (`Double value is: 1.5`).
pub fn describe_value(v: &ParameterValue) -> String {
    match v {
        ParameterValue::NotSet => "Parameter not set.".to_string(),
        ParameterValue::Boolean(b) => format!("Boolean value is: {}", if *b { "True" } else { "False" }),
        ParameterValue::Integer(i) => format!("Integer value is: {i}"),
        ParameterValue::Double(d) => format!("Double value is: {d:?}"),
        ParameterValue::String(s) => format!("String value is: {s}"),
        ParameterValue::ByteArray(a) => format!("Byte values are: {a:?}"),
        ParameterValue::BooleanArray(a) => format!("Boolean values are: {a:?}"),
        ParameterValue::IntegerArray(a) => format!("Integer values are: {a:?}"),
        ParameterValue::DoubleArray(a) => format!("Double values are: {a:?}"),
        ParameterValue::StringArray(a) => format!("String values are: {a:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_like_ros2_param_set() {
        assert_eq!(parse_value("1").ok(), Some(ParameterValue::Integer(1)));
        assert_eq!(parse_value("1.5").ok(), Some(ParameterValue::Double(1.5)));
        assert_eq!(parse_value("true").ok(), Some(ParameterValue::Boolean(true)));
        assert_eq!(parse_value("knee").ok(), Some(ParameterValue::String("knee".into())));
        assert_eq!(parse_value("[1.0, 2.5]").ok(), Some(ParameterValue::DoubleArray(vec![1.0, 2.5])));
        assert!(parse_value("{a: 1}").is_err());
        assert!(parse_value("[").is_err());
        assert_eq!(describe_value(&ParameterValue::Double(2.0)), "Double value is: 2.0");
    }

    #[test]
    fn a_description_prints_like_ros2_param_describe() {
        let d = crate::params::ParamDecl {
            name: "force_loop.kp_v_per_m".into(),
            kind: crate::params::Kind::Double,
            default: serde_json::json!(2000.0),
            description: "K_p, V per m of spring-length error.".into(),
            unit: Some("V/m".into()),
            min: Some(tendon_contract::schema::Bound { value: 0.0, exclusive: false }),
            max: None,
            choices: vec![],
            read_only: false,
            constraints: String::new(),
        };
        let p = ParamDescription::from_decl(&d);
        assert_eq!(p.floating_point_range, Some((0.0, f64::INFINITY, 0.0)));
        assert_eq!(
            p.text(),
            "Parameter name: force_loop.kp_v_per_m\n  Type: double\n  Description: K_p, V per m of spring-length error.\n  \
             Constraints:\n    Min value: 0.0\n    Max value: inf\n    Additional constraints: unit: V/m; range >= 0\n"
        );
    }

    #[test]
    fn node_names_are_checked() {
        assert_eq!(normalize("sea/sea_controller").ok().as_deref(), Some("/sea/sea_controller"));
        assert_eq!(normalize("/plant/").ok().as_deref(), Some("/plant"));
        assert!(normalize("/").is_err());
        assert!(normalize("/sea/9bad").is_err());
        assert!(normalize("/a b").is_err());
    }
}
