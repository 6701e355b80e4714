//! The six rcl_interfaces parameter services, served by the program itself.
//!
//! Every parameter is read once at startup, so while the program runs the values are
//! fixed (but for one the program keeps up to date: the node's `link_names` after a new
//! robot): get, list and describe answer from the values the program was started with,
//! and every set is refused with the reason, `use_sim_time` included. ros2-client's own
//! services accept any boolean for `use_sim_time` whatever the node's validator says
//! (its store checks that one parameter itself), and so answered "Set parameter
//! successful" for a change that did nothing; with `start_parameter_services(false)`
//! this module answers instead.

use crate::params::ParameterValue;
use futures::StreamExt;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::*;
use ros2_client::{Name, Node, Server, ServiceMapping, ServiceTypeName};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// The parameters as they were at startup, by name.
#[derive(Clone, Debug, Default)]
pub struct Frozen {
    values: BTreeMap<String, ParameterValue>,
}

/// Why a set is refused.
pub fn read_only_reason(name: &str) -> String {
    format!("parameter '{name}' is read-only while the node runs: restart the node to change it")
}

impl Frozen {
    pub fn new<'a>(values: impl IntoIterator<Item = (&'a str, ParameterValue)>) -> Frozen {
        Frozen { values: values.into_iter().map(|(n, v)| (n.to_string(), v)).collect() }
    }

    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names.iter().map(|n| self.values.get(n).cloned().unwrap_or(ParameterValue::NotSet).into()).collect()
    }

    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names.iter().map(|n| self.values.get(n).map_or(0, ParameterValue::to_parameter_type_raw)).collect()
    }

    /// rcl_interfaces/srv/ListParameters: with no prefixes, names with fewer than `depth`
    /// dots (0: any); with prefixes, the names equal to one or below it ("prefix.")
    /// within `depth` further levels. `prefixes` in the answer: the distinct namespaces
    /// (up to the last dot) of the names listed.
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let within = |levels: usize| depth == 0 || (levels as u64) < depth;
        let mut result = ListParametersResult { names: Vec::new(), prefixes: Vec::new() };
        for name in self.values.keys() {
            let listed = if prefixes.is_empty() {
                within(name.matches('.').count())
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name.strip_prefix(p.as_str()).and_then(|r| r.strip_prefix('.')).is_some_and(|r| within(r.matches('.').count() + 1))
                })
            };
            if !listed {
                continue;
            }
            result.names.push(name.clone());
            if let Some((ns, _)) = name.rsplit_once('.') {
                if !result.prefixes.iter().any(|p| p == ns) {
                    result.prefixes.push(ns.to_string());
                }
            }
        }
        result
    }

    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|n| {
                let value = self.values.get(n);
                raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: value.map_or(0, ParameterValue::to_parameter_type_raw),
                    description: if value.is_some() { "set at startup".into() } else { "unknown parameter".into() },
                    additional_constraints: "read at startup: restart the node to change it".into(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: Vec::new(),
                    integer_range: Vec::new(),
                }
            })
            .collect()
    }

    /// A value that follows the program's state (the node's `link_names` after a new
    /// robot); a name not declared at startup is left out.
    pub fn update(&mut self, name: &str, value: ParameterValue) {
        if let Some(v) = self.values.get_mut(name) {
            *v = value;
        }
    }

    /// Every set is refused: an unknown name as rclcpp refuses it, a known one as
    /// read-only.
    pub fn set(&self, name: &str) -> raw::SetParametersResult {
        let reason = if self.values.contains_key(name) {
            read_only_reason(name)
        } else {
            format!("parameter '{name}' is not declared (and parameters are read-only while the node runs)")
        };
        raw::SetParametersResult { successful: false, reason }
    }
}

/// The six servers; [`ParamServices::serve`] answers them until dropped.
pub struct ParamServices {
    /// Shared with the program, for [`Frozen::update`].
    frozen: Arc<Mutex<Frozen>>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
}

fn server<Q, A>(node: &mut Node, fqn: &str, service: &str, ty: &str) -> Result<Server<Q, A>, String>
where
    Q: ros2_client::Message + Clone + 'static,
    A: ros2_client::Message + 'static,
{
    let name = Name::new(fqn, service).map_err(|e| format!("service name '{fqn}/{service}': {e}"))?;
    let qos = crate::endpoints::service_qos();
    node.create_server(ServiceMapping::Enhanced, &name, &ServiceTypeName::new("rcl_interfaces", ty), qos.clone(), qos)
        .map_err(|e| format!("service '{fqn}/{service}': {e}"))
}

impl ParamServices {
    /// The servers under the node's name (`start_parameter_services(false)` on its
    /// options, or the names would be taken twice).
    pub fn new(node: &mut Node, frozen: Frozen) -> Result<ParamServices, String> {
        let fqn = node.fully_qualified_name();
        Ok(ParamServices {
            frozen: Arc::new(Mutex::new(frozen)),
            get: server(node, &fqn, "get_parameters", "GetParameters")?,
            types: server(node, &fqn, "get_parameter_types", "GetParameterTypes")?,
            set: server(node, &fqn, "set_parameters", "SetParameters")?,
            set_atomically: server(node, &fqn, "set_parameters_atomically", "SetParametersAtomically")?,
            list: server(node, &fqn, "list_parameters", "ListParameters")?,
            describe: server(node, &fqn, "describe_parameters", "DescribeParameters")?,
        })
    }

    /// The values the services answer with.
    pub fn values(&self) -> Arc<Mutex<Frozen>> {
        Arc::clone(&self.frozen)
    }

    /// Answers every request; a request that cannot be read or answered is dropped
    /// (the client times out, as with any lost reply).
    pub async fn serve(self) {
        // Never held across an await: the guard is taken for one answer.
        let f = || self.frozen.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut get = self.get.receive_request_stream();
        let mut types = self.types.receive_request_stream();
        let mut set = self.set.receive_request_stream();
        let mut set_atomically = self.set_atomically.receive_request_stream();
        let mut list = self.list.receive_request_stream();
        let mut describe = self.describe.receive_request_stream();
        loop {
            futures::select! {
                r = get.select_next_some() => if let Ok((id, q)) = r {
                    let values = f().get(&q.names);
                    let _ = self.get.async_send_response(id, GetParametersResponse { values }).await;
                },
                r = types.select_next_some() => if let Ok((id, q)) = r {
                    let values = f().types(&q.names);
                    let _ = self.types.async_send_response(id, GetParameterTypesResponse { values }).await;
                },
                r = set.select_next_some() => if let Ok((id, q)) = r {
                    let results = q.parameter.iter().map(|p| f().set(&p.name)).collect();
                    let _ = self.set.async_send_response(id, SetParametersResponse { results }).await;
                },
                r = set_atomically.select_next_some() => if let Ok((id, q)) = r {
                    // All or nothing: the first refusal refuses the whole set.
                    let result = q.parameter.iter().map(|p| f().set(&p.name)).next().unwrap_or(raw::SetParametersResult {
                        successful: true,
                        reason: String::new(),
                    });
                    let _ = self.set_atomically.async_send_response(id, SetParametersAtomicallyResponse { result }).await;
                },
                r = list.select_next_some() => if let Ok((id, q)) = r {
                    let result = f().list(&q.prefixes, q.depth);
                    let _ = self.list.async_send_response(id, ListParametersResponse { result }).await;
                },
                r = describe.select_next_some() => if let Ok((id, q)) = r {
                    let values = f().describe(&q.names);
                    let _ = self.describe.async_send_response(id, DescribeParametersResponse { values }).await;
                },
                complete => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frozen() -> Frozen {
        Frozen::new([
            ("use_sim_time", ParameterValue::Boolean(false)),
            ("pivot", ParameterValue::String("toe".into())),
            ("a.b", ParameterValue::Integer(1)),
            ("a.b.c", ParameterValue::Double(2.0)),
        ])
    }

    #[test]
    fn every_set_is_refused_use_sim_time_too() {
        let f = frozen();
        for name in ["use_sim_time", "pivot"] {
            let r = f.set(name);
            assert!(!r.successful);
            assert!(r.reason.contains(&format!("parameter '{name}' is read-only")), "{}", r.reason);
        }
        assert!(f.set("nope").reason.contains("not declared"));
        // nothing changed
        assert!(matches!(ParameterValue::from(f.get(&["use_sim_time".into()])[0].clone()), ParameterValue::Boolean(false)));
    }

    #[test]
    fn get_types_list_and_describe() {
        let f = frozen();
        assert!(matches!(ParameterValue::from(f.get(&["pivot".into(), "x".into()])[1].clone()), ParameterValue::NotSet));
        assert_eq!(f.types(&["pivot".into(), "a.b".into(), "x".into()]), [4, 2, 0]);
        let all = f.list(&[], 0);
        assert_eq!(all.names, ["a.b", "a.b.c", "pivot", "use_sim_time"]);
        assert_eq!(all.prefixes, ["a", "a.b"]);
        assert_eq!(f.list(&[], 1).names, ["pivot", "use_sim_time"]);
        // as rclcpp counts: the separator after the prefix is a level
        assert!(f.list(&["a".into()], 1).names.is_empty());
        assert_eq!(f.list(&["a".into()], 2).names, ["a.b"]);
        assert_eq!(f.list(&["a".into()], 0).names, ["a.b", "a.b.c"]);
        let d = f.describe(&["pivot".into()]);
        assert!(d[0].read_only && d[0].r#type == 4);
    }
}
