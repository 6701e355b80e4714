// sros2_peer: the secured peer of the SROS2 tests, a Fast DDS program as rmw_fastrtps
// would make one (the PyPI ROS wheels' Fast DDS has no security; Debian's libfastrtps-dev
// 2.9 has it). One participant that
//   * publishes sensor_msgs/JointState on rt/<ns>/joint_states (reliable, keep last 10,
//     as rclpy's default publisher) at --rate Hz with the --joint values,
//   * subscribes geometry_msgs/PointStamped on rt/<ns>/com and tf2_msgs/TFMessage on
//     rt/tf, printing each sample (or, with --quiet, only the counts), and optionally
//     rt/<ns>/joint_states (--echo-joint-states),
// secured with the files of an SROS2 enclave (--enclave DIR) under the property names
// rmw_fastrtps sets, or unsecured without --enclave. The messages are CDR-encoded by
// hand with Fast CDR (no generated type support), in ROS 2's type names.
//
// Output (stdout, one event a line, flushed): "ready", "auth ok|failed GUID",
// "matched js|com|tf N", "com SEC NSEC FRAME X Y Z", "tf SEC NSEC N CHILD,CHILD,...",
// with --echo-joint-states also "js SEC NSEC NAME=Q ..." for the JointStates others publish,
// "sent N com N tf N t SECONDS" every --report-period (1 s), and "summary sent=N com=N
// tf=N" at the end (after --seconds,
// or on SIGINT/SIGTERM).

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/config.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#if !HAVE_SECURITY
#error "this Fast DDS is built without security (HAVE_SECURITY 0): install Debian's libfastrtps-dev"
#endif

using namespace eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::rtps::InstanceHandle_t;

namespace {

std::mutex out_mutex;
void say(const std::string& line)
{
    std::lock_guard<std::mutex> lock(out_mutex);
    std::fputs(line.c_str(), stdout);
    std::fputc('\n', stdout);
    std::fflush(stdout);
}

std::atomic<bool> stop{false};
void on_signal(int) { stop = true; }

// ---- messages ---------------------------------------------------------------------------

struct Header {
    int32_t sec = 0;
    uint32_t nanosec = 0;
    std::string frame_id;
};

struct JointState {
    Header header;
    std::vector<std::string> name;
    std::vector<double> position, velocity, effort;
};

struct PointStamped {
    Header header;
    double x = 0, y = 0, z = 0;
};

struct TfMessage {
    struct T {
        Header header;
        std::string child;
        double v[7];
    };
    std::vector<T> transforms;
};

void put(eprosima::fastcdr::Cdr& c, const Header& h) { c << h.sec << h.nanosec << h.frame_id; }
void get(eprosima::fastcdr::Cdr& c, Header& h) { c >> h.sec >> h.nanosec >> h.frame_id; }

void put(eprosima::fastcdr::Cdr& c, const JointState& m)
{
    put(c, m.header);
    c << m.name << m.position << m.velocity << m.effort;
}
void get(eprosima::fastcdr::Cdr& c, JointState& m)
{
    get(c, m.header);
    c >> m.name >> m.position >> m.velocity >> m.effort;
}
void put(eprosima::fastcdr::Cdr& c, const PointStamped& m)
{
    put(c, m.header);
    c << m.x << m.y << m.z;
}
void get(eprosima::fastcdr::Cdr& c, PointStamped& m)
{
    get(c, m.header);
    c >> m.x >> m.y >> m.z;
}
void put(eprosima::fastcdr::Cdr& c, const TfMessage& m)
{
    c << static_cast<uint32_t>(m.transforms.size());
    for (const auto& t : m.transforms) {
        put(c, t.header);
        c << t.child;
        for (double v : t.v) c << v;
    }
}
void get(eprosima::fastcdr::Cdr& c, TfMessage& m)
{
    uint32_t n = 0;
    c >> n;
    m.transforms.resize(n);
    for (auto& t : m.transforms) {
        get(c, t.header);
        c >> t.child;
        for (double& v : t.v) c >> v;
    }
}

// A keyless ROS 2 type: CDR with its encapsulation header, as rmw_fastrtps writes it.
template <class M>
class RosType : public TopicDataType {
public:
    explicit RosType(const char* name)
    {
        setName(name);
        m_typeSize = 1 << 16;  // upper bound of the serialized size (the messages here are small)
        m_isGetKeyDefined = false;
        auto_fill_type_object(false);
        auto_fill_type_information(false);
    }
    bool serialize(void* data, SerializedPayload_t* payload) override
    {
        eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(payload->data), payload->max_size);
        eprosima::fastcdr::Cdr c(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
        payload->encapsulation = c.endianness() == eprosima::fastcdr::Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
        try {
            c.serialize_encapsulation();
            put(c, *static_cast<M*>(data));
        } catch (...) {
            return false;
        }
        payload->length = static_cast<uint32_t>(c.getSerializedDataLength());
        return true;
    }
    bool deserialize(SerializedPayload_t* payload, void* data) override
    {
        eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(payload->data), payload->length);
        eprosima::fastcdr::Cdr c(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
        try {
            c.read_encapsulation();
            get(c, *static_cast<M*>(data));
        } catch (...) {
            return false;
        }
        return true;
    }
    std::function<uint32_t()> getSerializedSizeProvider(void* data) override
    {
        return [this, data]() -> uint32_t {
            // Serialized into a scratch buffer: exact, and cheap for these small messages.
            thread_local std::vector<char> scratch(m_typeSize);
            eprosima::fastcdr::FastBuffer fb(scratch.data(), scratch.size());
            eprosima::fastcdr::Cdr c(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
            try {
                c.serialize_encapsulation();
                put(c, *static_cast<M*>(data));
            } catch (...) {
                return m_typeSize;
            }
            return static_cast<uint32_t>(c.getSerializedDataLength());
        };
    }
    void* createData() override { return new M(); }
    void deleteData(void* data) override { delete static_cast<M*>(data); }
    bool getKey(void*, InstanceHandle_t*, bool) override { return false; }
};

// ---- listeners --------------------------------------------------------------------------

std::string guid_text(const eprosima::fastrtps::rtps::GUID_t& g)
{
    std::ostringstream s;
    s << g;
    return s.str();
}

class ParticipantEvents : public DomainParticipantListener {
public:
    void onParticipantAuthentication(DomainParticipant*,
                                     eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override
    {
        bool ok = info.status == eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHORIZED_PARTICIPANT;
        say(std::string("auth ") + (ok ? "ok " : "failed ") + guid_text(info.guid));
    }
};

class Matched : public DataWriterListener {
public:
    void on_publication_matched(DataWriter*, const PublicationMatchedStatus& s) override
    {
        say("matched js " + std::to_string(s.current_count));
    }
};

bool quiet = false;
std::atomic<long> com_count{0}, tf_count{0};

class ComReader : public DataReaderListener {
public:
    void on_subscription_matched(DataReader*, const SubscriptionMatchedStatus& s) override
    {
        say("matched com " + std::to_string(s.current_count));
    }
    void on_data_available(DataReader* r) override
    {
        PointStamped m;
        SampleInfo info;
        while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) continue;
            ++com_count;
            if (quiet) continue;
            char line[256];
            std::snprintf(line, sizeof line, "com %d %u %s %.17g %.17g %.17g", m.header.sec, m.header.nanosec,
                          m.header.frame_id.c_str(), m.x, m.y, m.z);
            say(line);
        }
    }
};

class TfReader : public DataReaderListener {
public:
    void on_subscription_matched(DataReader*, const SubscriptionMatchedStatus& s) override
    {
        say("matched tf " + std::to_string(s.current_count));
    }
    void on_data_available(DataReader* r) override
    {
        TfMessage m;
        SampleInfo info;
        while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) continue;
            ++tf_count;
            if (quiet) continue;
            std::string children;
            for (const auto& t : m.transforms) children += (children.empty() ? "" : ",") + t.child;
            const Header h = m.transforms.empty() ? Header{} : m.transforms[0].header;
            say("tf " + std::to_string(h.sec) + " " + std::to_string(h.nanosec) + " " +
                std::to_string(m.transforms.size()) + " " + children);
        }
    }
};

class JsReader : public DataReaderListener {
public:
    void on_data_available(DataReader* r) override
    {
        JointState m;
        SampleInfo info;
        while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
            if (!info.valid_data) continue;
            std::string line = "js " + std::to_string(m.header.sec) + " " + std::to_string(m.header.nanosec);
            for (size_t i = 0; i < m.name.size(); ++i) {
                char v[64];
                std::snprintf(v, sizeof v, "=%.17g", i < m.position.size() ? m.position[i] : 0.0);
                line += " " + m.name[i] + v;
            }
            say(line);
        }
    }
};

int usage()
{
    std::fputs(
        "usage: sros2_peer [--enclave DIR] [--domain N] [--ns /NS] [--rate HZ] [--seconds S]\n"
        "                  [--joint NAME=Q[:QD]]... [--no-publish] [--echo-joint-states] [--no-tf]\n"
        "                  [--quiet] [--report-period S]\n",
        stderr);
    return 2;
}

}  // namespace

int main(int argc, char** argv)
{
    std::string enclave, ns;
    int domain = 0;
    double rate = 50, seconds = 0;
    bool publish = true, echo_js = false, tf = true;
    double report_period = 1.0;
    JointState js;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "sros2_peer: %s needs a value\n", a.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (a == "--enclave") enclave = next();
        else if (a == "--domain") domain = std::stoi(next());
        else if (a == "--ns") ns = next();
        else if (a == "--rate") rate = std::stod(next());
        else if (a == "--seconds") seconds = std::stod(next());
        else if (a == "--no-publish") publish = false;
        else if (a == "--quiet") quiet = true;
        else if (a == "--echo-joint-states") echo_js = true;
        else if (a == "--no-tf") tf = false;
        else if (a == "--report-period") report_period = std::stod(next());
        else if (a == "--joint") {
            std::string v = next();
            auto eq = v.find('=');
            if (eq == std::string::npos) return usage();
            js.name.push_back(v.substr(0, eq));
            std::string q = v.substr(eq + 1);
            auto colon = q.find(':');
            js.position.push_back(std::stod(q.substr(0, colon)));
            js.velocity.push_back(colon == std::string::npos ? 0.0 : std::stod(q.substr(colon + 1)));
        } else return usage();
    }
    while (!ns.empty() && ns.back() == '/') ns.pop_back();
    if (!ns.empty() && ns[0] != '/') ns = "/" + ns;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    DomainParticipantQos pq = PARTICIPANT_QOS_DEFAULT;
    pq.name(enclave.empty() ? "sros2_peer" : enclave.c_str());
    if (!enclave.empty()) {
        // As rmw_fastrtps_shared_cpp's apply_security_options (file:// URIs into the enclave).
        auto& p = pq.properties().properties();
        const std::string f = "file://" + enclave + "/";
        p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
        p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", f + "identity_ca.cert.pem");
        p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", f + "cert.pem");
        p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", f + "key.pem");
        p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
        p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
        p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", f + "permissions_ca.cert.pem");
        p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", f + "governance.p7s");
        p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", f + "permissions.p7s");
    }
    // UDP only: Fast DDS 2.9's shared-memory segments in /dev/shm are not compatible with
    // those of the 2.14 in the ROS wheels (rclpy processes beside it), and the node under
    // test (RustDDS) speaks UDP anyway.
    pq.transport().use_builtin_transports = false;
    pq.transport().user_transports.push_back(
        std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>());
    ParticipantEvents participant_events;
    DomainParticipant* participant = DomainParticipantFactory::get_instance()->create_participant(
        domain, pq, &participant_events, StatusMask::none());
    if (participant == nullptr) {
        std::fprintf(stderr, "sros2_peer: cannot create the participant (enclave '%s')\n", enclave.c_str());
        return 1;
    }

    TypeSupport js_type(new RosType<JointState>("sensor_msgs::msg::dds_::JointState_"));
    TypeSupport com_type(new RosType<PointStamped>("geometry_msgs::msg::dds_::PointStamped_"));
    TypeSupport tf_type(new RosType<TfMessage>("tf2_msgs::msg::dds_::TFMessage_"));
    js_type.register_type(participant);
    com_type.register_type(participant);
    tf_type.register_type(participant);

    Topic* js_topic = participant->create_topic("rt" + ns + "/joint_states", js_type.get_type_name(), TOPIC_QOS_DEFAULT);
    Topic* com_topic = participant->create_topic("rt" + ns + "/com", com_type.get_type_name(), TOPIC_QOS_DEFAULT);
    Topic* tf_topic = participant->create_topic("rt/tf", tf_type.get_type_name(), TOPIC_QOS_DEFAULT);
    if (!js_topic || !com_topic || !tf_topic) {
        std::fprintf(stderr, "sros2_peer: cannot create the topics (denied by its permissions?)\n");
        return 1;
    }
    Publisher* pub = participant->create_publisher(PUBLISHER_QOS_DEFAULT);
    Subscriber* sub = participant->create_subscriber(SUBSCRIBER_QOS_DEFAULT);

    DataWriterQos wq = DATAWRITER_QOS_DEFAULT;
    wq.reliability().kind = RELIABLE_RELIABILITY_QOS;
    wq.durability().kind = VOLATILE_DURABILITY_QOS;
    wq.history().kind = KEEP_LAST_HISTORY_QOS;
    wq.history().depth = 10;
    // rmw_fastrtps publishes synchronously unless asked otherwise
    wq.publish_mode().kind = SYNCHRONOUS_PUBLISH_MODE;
    Matched matched;
    DataWriter* writer = publish ? pub->create_datawriter(js_topic, wq, &matched) : nullptr;
    if (publish && !writer) {
        std::fprintf(stderr, "sros2_peer: cannot create the JointState writer\n");
        return 1;
    }
    DataReaderQos rq = DATAREADER_QOS_DEFAULT;
    rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
    rq.durability().kind = VOLATILE_DURABILITY_QOS;
    rq.history().kind = KEEP_LAST_HISTORY_QOS;
    rq.history().depth = 100;
    ComReader com_listener;
    TfReader tf_listener;
    DataReader* com_reader = sub->create_datareader(com_topic, rq, &com_listener);
    DataReader* tf_reader = tf ? sub->create_datareader(tf_topic, rq, &tf_listener) : nullptr;
    JsReader js_listener;
    DataReader* js_reader = echo_js ? sub->create_datareader(js_topic, rq, &js_listener) : nullptr;
    if (!com_reader || (tf && !tf_reader) || (echo_js && !js_reader)) {
        std::fprintf(stderr, "sros2_peer: cannot create the readers\n");
        return 1;
    }
    say("ready");

    long sent = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const auto period = std::chrono::nanoseconds(static_cast<long long>(1e9 / (rate > 0 ? rate : 1)));
    auto next = t0;
    auto last_report = t0;
    while (!stop) {
        const auto now = std::chrono::steady_clock::now();
        if (seconds > 0 && now - t0 >= std::chrono::duration<double>(seconds)) break;
        if (writer) {
            const auto wall = std::chrono::system_clock::now().time_since_epoch();
            const long long ns_now = std::chrono::duration_cast<std::chrono::nanoseconds>(wall).count();
            js.header.sec = static_cast<int32_t>(ns_now / 1000000000LL);
            js.header.nanosec = static_cast<uint32_t>(ns_now % 1000000000LL);
            if (writer->write(&js)) ++sent;
        }
        if (now - last_report >= std::chrono::duration<double>(report_period)) {
            last_report = now;
            const double t = std::chrono::duration<double>(now - t0).count();
            char line[160];
            std::snprintf(line, sizeof line, "sent %ld com %ld tf %ld t %.6f", sent, com_count.load(),
                          tf_count.load(), t);
            say(line);
        }
        next += period;
        const auto after = std::chrono::steady_clock::now();
        if (next < after - 10 * period) next = after;  // fell far behind: do not burst
        std::this_thread::sleep_until(next);
    }
    say("summary sent=" + std::to_string(sent) + " com=" + std::to_string(com_count.load()) +
        " tf=" + std::to_string(tf_count.load()));
    participant->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(participant);
    return 0;
}
