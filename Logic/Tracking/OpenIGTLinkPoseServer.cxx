// POSIX listening socket (igtl::ServerSocket binds every interface and has no
// bind address) and the OpenIGTLink library's message classes for packing.
#include "OpenIGTLinkPoseServer.h"

#include <igtlStringMessage.h>
#include <igtlTimeStamp.h>
#include <igtlTransformMessage.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace lapnav
{
namespace tracking
{
struct OpenIGTLinkPoseServer::Internals
{
  OpenIGTLinkPoseServerOptions Options;
  int Listener = -1;
  int BoundPort = 0;
  mutable std::mutex Mutex;
  mutable std::condition_variable ClientArrived;
  std::vector<int> Clients;
  std::atomic<bool> Stopping{ false };
  std::thread AcceptThread;

  void Accept()
  {
    while (!this->Stopping)
    {
      pollfd descriptor{ this->Listener, POLLIN, 0 };
      if (::poll(&descriptor, 1, 50) <= 0)
      {
        continue;
      }
      const int fd = ::accept4(this->Listener, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0)
      {
        continue;
      }
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
      // A client that stops reading must not stall the others for ever.
      timeval timeout{ 1, 0 };
      ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof(timeout));
      {
        std::lock_guard<std::mutex> lock(this->Mutex);
        this->Clients.push_back(fd);
      }
      this->ClientArrived.notify_all();
    }
  }

  std::size_t Broadcast(const void* data, std::size_t size)
  {
    std::lock_guard<std::mutex> lock(this->Mutex);
    std::vector<int> alive;
    for (const int fd : this->Clients)
    {
      const char* p = static_cast<const char*>(data);
      std::size_t left = size;
      bool ok = true;
      while (left > 0)
      {
        const ssize_t sent = ::send(fd, p, left, MSG_NOSIGNAL);
        if (sent <= 0)
        {
          ok = false;
          break;
        }
        p += sent;
        left -= static_cast<std::size_t>(sent);
      }
      if (ok)
      {
        alive.push_back(fd);
      }
      else
      {
        ::close(fd);
      }
    }
    this->Clients.swap(alive);
    return this->Clients.size();
  }
};

namespace
{
void Stamp(igtl::MessageBase* message, double senderTime)
{
  igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
  if (senderTime > 0.0)
  {
    stamp->SetTime(senderTime);
  }
  else
  {
    stamp->GetTime();
  }
  message->SetTimeStamp(stamp);
}

void CheckDeviceName(const std::string& name)
{
  if (name.empty() || name.size() > 20)
  {
    throw std::invalid_argument("OpenIGTLink device name '" + name + "' must have 1 to 20 characters");
  }
}
} // namespace

OpenIGTLinkPoseServer::OpenIGTLinkPoseServer(OpenIGTLinkPoseServerOptions options)
  : Impl(std::make_unique<Internals>())
{
  if (options.Port < 0 || options.Port > 65535)
  {
    throw std::invalid_argument("OpenIGTLink server: port " + std::to_string(options.Port) + " is outside 0-65535");
  }
  this->Impl->Options = options;
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(options.Port));
  if (::inet_pton(AF_INET, options.Host.c_str(), &address.sin_addr) != 1)
  {
    throw std::runtime_error("OpenIGTLink server: '" + options.Host + "' is not an IPv4 address");
  }
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 || ::listen(fd, 8) != 0)
  {
    const std::string error = std::strerror(errno);
    if (fd >= 0)
    {
      ::close(fd);
    }
    throw std::runtime_error("OpenIGTLink server: cannot listen on " + options.Host + ":" +
      std::to_string(options.Port) + ": " + error);
  }
  socklen_t length = sizeof(address);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  this->Impl->Listener = fd;
  this->Impl->BoundPort = ntohs(address.sin_port);
  this->Impl->AcceptThread = std::thread([this] { this->Impl->Accept(); });
}

OpenIGTLinkPoseServer::~OpenIGTLinkPoseServer()
{
  this->Stop();
}

int OpenIGTLinkPoseServer::Port() const
{
  return this->Impl->BoundPort;
}

std::size_t OpenIGTLinkPoseServer::ClientCount() const
{
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  return this->Impl->Clients.size();
}

bool OpenIGTLinkPoseServer::WaitForClient(double seconds) const
{
  std::unique_lock<std::mutex> lock(this->Impl->Mutex);
  return this->Impl->ClientArrived.wait_for(
    lock, std::chrono::duration<double>(seconds), [this] { return !this->Impl->Clients.empty(); });
}

std::size_t OpenIGTLinkPoseServer::SendPose(const ToolPose& pose, double senderTime)
{
  CheckDeviceName(pose.Name);
  if (!pose.Matrix.allFinite())
  {
    throw std::invalid_argument("OpenIGTLink server: pose " + pose.Name + " has a non-finite element");
  }
  igtl::TransformMessage::Pointer message = igtl::TransformMessage::New();
  message->SetDeviceName(pose.Name.c_str());
  igtl::Matrix4x4 m;
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      m[r][c] = static_cast<float>(pose.Matrix(r, c));
    }
  }
  message->SetMatrix(m);
  Stamp(message, senderTime);
  message->Pack();
  return this->Impl->Broadcast(message->GetPackPointer(), static_cast<std::size_t>(message->GetPackSize()));
}

std::size_t OpenIGTLinkPoseServer::SendString(const std::string& deviceName, const std::string& text, double senderTime)
{
  CheckDeviceName(deviceName);
  if (text.size() > 65535)
  {
    throw std::invalid_argument("OpenIGTLink server: a STRING holds at most 65535 bytes, not " +
      std::to_string(text.size()));
  }
  igtl::StringMessage::Pointer message = igtl::StringMessage::New();
  message->SetDeviceName(deviceName.c_str());
  message->SetString(text.c_str());
  Stamp(message, senderTime);
  message->Pack();
  return this->Impl->Broadcast(message->GetPackPointer(), static_cast<std::size_t>(message->GetPackSize()));
}

void OpenIGTLinkPoseServer::Stop()
{
  this->Impl->Stopping = true;
  if (this->Impl->AcceptThread.joinable())
  {
    this->Impl->AcceptThread.join();
  }
  std::lock_guard<std::mutex> lock(this->Impl->Mutex);
  for (const int fd : this->Impl->Clients)
  {
    ::close(fd);
  }
  this->Impl->Clients.clear();
  if (this->Impl->Listener >= 0)
  {
    ::close(this->Impl->Listener);
    this->Impl->Listener = -1;
  }
}
} // namespace tracking
} // namespace lapnav
